"""The node's two outputs of one step agree: iceoryx2 shared memory vs DDS ``muscle_state``.

Issue 6, point 4. Inside the isolated network namespace (scripts/netns-run) this starts
``myolattice node`` with shared memory under a short private iceoryx2 root and prefix,
drives it with a constant excitation from rclpy, reads every frame with the Python shm
consumer (python/myolattice_shm.py, PyPI iceoryx2 0.10) while an rclpy subscriber
(generated ``myolattice/msg/MuscleState``) receives ``muscle_state``, and checks that for
the same simulation step both carry the same numbers.

Both sides carry ``step`` (``MuscleState.step`` / ``ShmFrameHeader.step``) and the
simulation ``time``; frames are matched on ``step`` and the times must be equal too.
Every compared quantity is a float64 on both sides (geometry_msgs/Vector3 force,
float64 volume, volume_error, muscle_tendon_length; f64 header fields), copied from the
same ``MuscleState`` without arithmetic, so equality must be exact (the node never
publishes non-finite states, so its NaN guard never changes a value).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import BIN, DOMAIN_ID, ROOT, NodeProcess, require_binary, require_netns, wait_until

sys.path.insert(0, str(ROOT / "python"))
iox2 = pytest.importorskip("iceoryx2")
import myolattice_shm as shm  # noqa: E402

NS = "/shmdds"
NODE = "myolattice"
EXCITATION = 0.6
MIN_MATCHED = 20


class Sandbox:
    """A private iceoryx2 prefix + short root folder; removes what is left at the end."""

    def __init__(self):
        self.prefix = f"myosd{os.getpid()}x{time.monotonic_ns() % 100000}_"
        # Short on purpose: iceoryx2 puts Unix sockets under it (sun_path <= 107 bytes).
        self.root = Path("/tmp") / (self.prefix + "iox2")

    def shm_files(self) -> list[str]:
        return [f for f in os.listdir("/dev/shm") if f.startswith(self.prefix)]

    def cleanup(self) -> list[str]:
        left = self.shm_files()
        for f in left:
            try:
                os.unlink(os.path.join("/dev/shm", f))
            except FileNotFoundError:
                pass
        subprocess.run(["rm", "-rf", str(self.root)], check=True, timeout=30)
        return left


@pytest.fixture
def sandbox():
    sb = Sandbox()
    yield sb
    left = sb.cleanup()
    print(f"[shm_dds] removed leftover /dev/shm files {left} and {sb.root}")
    assert not sb.shm_files(), f"/dev/shm files with prefix {sb.prefix} remain"
    assert not sb.root.exists(), f"{sb.root} remains"


@pytest.fixture
def shm_node(sandbox, tmp_path, ros_ws):
    """``myolattice node`` in namespace /shmdds publishing to shm under the sandbox; stopped by PID."""
    require_netns()
    require_binary()
    env = dict(os.environ)
    env.setdefault("RUST_LOG", "info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn")
    env.setdefault("ROS_DISTRO", "jazzy")
    env["ROS_DOMAIN_ID"] = str(DOMAIN_ID)
    argv = [str(BIN), "node", "--ros-args", "-r", f"__ns:={NS}", "-r", f"__node:={NODE}",
            "-p", "shm.enable:=true", "-p", f"shm.prefix:={sandbox.prefix}", "-p", f"shm.root_path:={sandbox.root}",
            "-p", "marker_rate:=0.0", "-p", "input_timeout:=0.0"]
    p = NodeProcess(argv, tmp_path / "shm-dds-node.log", env)
    try:
        yield p
    finally:
        rc = p.stop(signal.SIGINT, timeout=10)
        print(f"[shm_dds] node exited with {rc}")


class ShmReader:
    """Drains the shm consumer in a thread: step -> (time, header values, fibre means)."""

    def __init__(self, consumer: shm.ShmConsumer):
        self.consumer = consumer
        self.frames: dict[int, dict] = {}
        self.sequences: list[int] = []
        self.lock = threading.Lock()
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            while not self._stop.is_set():
                f = self.consumer.wait(timeout=0.1)
                if f is None:
                    continue
                h = f.header
                rec = {
                    "time": h.time,
                    "force": tuple(h.force[:]),
                    "volume": h.volume,
                    "rest_volume": h.rest_volume,
                    "volume_error": h.volume_error,
                    "muscle_tendon_length": h.muscle_tendon_length,
                    "kinetic_energy": h.kinetic_energy,
                    "potential_energy": h.potential_energy,
                    "mean_activation": float(f.fibres["activation"].mean()),
                    "mean_excitation": float(f.fibres["excitation"].mean()),
                    "publish_time_ns": h.publish_time_ns,
                }
                with self.lock:
                    self.frames[h.step] = rec
                    self.sequences.append(h.sequence)
        except BaseException as e:  # noqa: BLE001 - reported by the test
            self.error = e

    def count(self) -> int:
        with self.lock:
            return len(self.frames)

    def stop(self):
        self._stop.set()
        self.thread.join(timeout=5)
        assert not self.thread.is_alive(), "shm reader thread did not stop"


def open_consumer(sandbox: Sandbox, proc: NodeProcess, timeout: float = 20.0) -> shm.ShmConsumer:
    service = shm.service_name_for(NS, NODE)
    deadline = time.monotonic() + timeout
    while True:
        try:
            return shm.ShmConsumer(service, prefix=sandbox.prefix, root_path=str(sandbox.root),
                                   node_name="myolattice_shm_dds_test")
        except iox2.PublishSubscribeOpenError:
            if not proc.alive():
                raise AssertionError(f"node exited ({proc.proc.returncode}):\n{proc.log()[-4000:]}")
            if time.monotonic() > deadline:
                raise AssertionError(f"shm service {service} not opened in {timeout} s:\n{proc.log()[-4000:]}")
            time.sleep(0.02)


def test_dds_muscle_state_equals_shm_frames(shm_node, sandbox, rclpy_node):
    from myolattice.msg import ActivationCommand, MuscleState
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    t_start = time.monotonic()
    p = shm_node
    n = rclpy_node
    wait_until(lambda: "shared memory: iceoryx2 service" in p.log(), 30, "node's shm publisher", proc=p)
    assert f"{NS}/{NODE}/shm_state" in p.log()

    dds: dict[int, MuscleState] = {}
    dds_lock = threading.Lock()

    def on_state(msg):
        with dds_lock:
            dds[msg.step] = msg

    sub = n.create_subscription(MuscleState, f"{NS}/muscle_state", on_state, qos_profile_sensor_data)
    pub = n.create_publisher(ActivationCommand, f"{NS}/activation",
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                        history=HistoryPolicy.KEEP_LAST))
    consumer = open_consumer(sandbox, p)
    reader = ShmReader(consumer)
    stop_cmd = threading.Event()

    def command_loop():
        while not stop_cmd.is_set():
            m = ActivationCommand()
            m.excitation = [EXCITATION]
            pub.publish(m)
            stop_cmd.wait(0.05)

    cmd_thread = threading.Thread(target=command_loop, daemon=True)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0, 25, "node's activation subscription", proc=p)
        cmd_thread.start()

        def n_excited():
            with dds_lock:
                return sum(1 for m in dds.values() if m.mean_excitation == pytest.approx(EXCITATION))

        wait_until(lambda: n_excited() > 0, 15, f"excitation {EXCITATION} applied (DDS)", proc=p)

        # Collect until enough excited steps are on both sides (bounded).
        def matched_steps():
            with dds_lock, reader.lock:
                return [k for k, m in dds.items() if k in reader.frames
                        and m.mean_excitation == pytest.approx(EXCITATION)]

        wait_until(lambda: len(matched_steps()) >= 10 * MIN_MATCHED, 15, "steps on both DDS and shm", proc=p)
        assert reader.error is None, repr(reader.error)
    finally:
        stop_cmd.set()
        if cmd_thread.is_alive():
            cmd_thread.join(timeout=5)
        reader.stop()
        consumer.close()
        n.destroy_subscription(sub)
        n.destroy_publisher(pub)
    assert reader.error is None, repr(reader.error)

    with dds_lock:
        msgs = dict(dds)
    frames = dict(reader.frames)
    steps = sorted(k for k in msgs if k in frames)
    assert len(steps) >= MIN_MATCHED, f"only {len(steps)} steps matched ({len(msgs)} DDS, {len(frames)} shm)"
    excited = [k for k in steps if msgs[k].mean_excitation == pytest.approx(EXCITATION)]
    assert len(excited) >= MIN_MATCHED

    max_diff = 0.0
    stamp_offsets = []
    for k in steps:
        m, f = msgs[k], frames[k]
        assert m.time == f["time"], (k, m.time, f["time"])
        got = {
            "force": (m.force.x, m.force.y, m.force.z),
            "volume": m.volume,
            "rest_volume": m.rest_volume,
            "volume_error": m.volume_error,
            "muscle_tendon_length": m.muscle_tendon_length,
            "kinetic_energy": m.kinetic_energy,
            "potential_energy": m.potential_energy,
        }
        for key, v in got.items():
            want = f[key]
            vs, ws = (v, want) if key == "force" else ((v,), (want,))
            for a, b in zip(vs, ws):
                assert math.isfinite(a) and math.isfinite(b), (k, key)
                max_diff = max(max_diff, abs(a - b))
            assert vs == ws, f"step {k}: {key} DDS {vs} != shm {ws}"
        # Derived quantities of the message agree with the raw frame.
        assert m.tendon_force == pytest.approx(math.sqrt(sum(x * x for x in f["force"])), rel=1e-12, abs=1e-12)
        assert m.mean_activation == pytest.approx(f["mean_activation"], abs=1e-12)
        assert m.mean_excitation == pytest.approx(f["mean_excitation"], abs=1e-12)
        stamp_offsets.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec - f["publish_time_ns"])

    # The excited steps really move the muscle: not a trivially constant comparison.
    forces = [msgs[k].tendon_force for k in excited]
    assert max(forces) > 0.0
    assert len({msgs[k].volume for k in steps}) > 1 or len(set(forces)) > 1
    seqs = reader.sequences
    assert all(b > a for a, b in zip(seqs, seqs[1:])), "shm sequence numbers strictly increase"
    stamp_offsets.sort()
    med_off_ms = stamp_offsets[len(stamp_offsets) // 2] / 1e6
    print(f"\n[shm_dds] {len(steps)} steps matched ({len(excited)} at excitation {EXCITATION}); "
          f"{len(msgs)} DDS msgs, {len(frames)} shm frames (seq {seqs[0]}..{seqs[-1]}); "
          f"max |DDS - shm| = {max_diff:.3g}; tendon force {min(forces):.3f}..{max(forces):.3f} N; "
          f"median stamp - shm publish time {med_off_ms:.3f} ms; {time.monotonic() - t_start:.1f} s")
