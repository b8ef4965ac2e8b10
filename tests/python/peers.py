#!/usr/bin/env python3
"""Peer processes for the fault and soak tests (issue 8): each runs as its own OS
process, so a test can SIGKILL it mid-stream by PID.

    peers.py activation-pub --topic /ns/activation --value 0.8 --rate 100
    peers.py subscriber --ns /ns
    peers.py shm-consumer --service /ns/myolattice/shm_state --prefix P --root R

Each prints JSON lines on stdout (flushed): ``{"event": "ready", ...}`` once it is
connected, then a status line every ``--report`` seconds. The DDS peers must run in
the test's isolated network namespace (they inherit it from pytest under
scripts/netns-run) and on its ROS_DOMAIN_ID (inherited from the environment).

The shared-memory consumer never restarts itself: when frames stop it keeps its
ports and waits; when the publisher comes back (new ``session_id``) it carries on
with the new session. If the service itself is gone (publisher recreated it after
every user died) it reopens it: ``reconnects`` counts that.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def emit(obj: dict) -> None:
    obj.setdefault("t", time.monotonic())
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def _stop_flag() -> threading.Event:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def _ros_types():
    """Makes the colcon-built interface package importable (as conftest.ros_ws does)."""
    domain = os.environ.get("ROS_DOMAIN_ID")
    sys.path.insert(0, str(HERE))
    from conftest import INSTALL, activate_install  # noqa: E402  (sets ROS_DOMAIN_ID: keep the test's)

    if domain is not None:
        os.environ["ROS_DOMAIN_ID"] = domain
    # As in the test process: rclpy and the message packages ours depend on are loaded first
    # (their own RPATHs find the venv's ROS libraries), then the generated libraries.
    import rclpy  # noqa: F401
    import builtin_interfaces.msg  # noqa: F401
    import geometry_msgs.msg  # noqa: F401
    import std_msgs.msg  # noqa: F401

    activate_install(INSTALL)


# --------------------------------------------------------------------------- DDS peers


def activation_pub(args) -> int:
    """Publishes ActivationCommand(excitation=[value]) at `rate` Hz (reliable, keep last 10)."""
    _ros_types()
    import rclpy
    from myolattice.msg import ActivationCommand
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    stop = _stop_flag()
    rclpy.init()
    node = rclpy.create_node(args.name)
    pub = node.create_publisher(ActivationCommand, args.topic,
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                           history=HistoryPolicy.KEEP_LAST))
    t0 = time.monotonic()
    while pub.get_subscription_count() == 0 and not stop.is_set():
        if time.monotonic() - t0 > args.match_timeout:
            emit({"event": "error", "reason": f"no subscriber on {args.topic} after {args.match_timeout} s"})
            return 1
        time.sleep(0.05)
    emit({"event": "ready", "pid": os.getpid()})
    period = 1.0 / args.rate
    n = 0
    next_t = time.monotonic()
    last_report = next_t
    while not stop.is_set():
        m = ActivationCommand()
        # --toggle: alternate 0 and 1 (extreme excitation steps), else a constant value
        m.excitation = [float(n % 2) if args.toggle else args.value]
        pub.publish(m)
        n += 1
        now = time.monotonic()
        if now - last_report >= args.report:
            last_report = now
            emit({"event": "status", "sent": n})
        next_t += period
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -0.2:  # far behind (loaded machine): do not burst
            next_t = time.monotonic()
    emit({"event": "done", "sent": n})
    node.destroy_node()
    rclpy.shutdown()
    return 0


def subscriber(args) -> int:
    """Subscribes to every output of the node in namespace `ns` and counts messages."""
    _ros_types()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from myolattice.msg import ControlLattice, FibreStates, ModelInfo, MuscleState
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from visualization_msgs.msg import MarkerArray

    stop = _stop_flag()
    rclpy.init()
    node = rclpy.create_node(args.name)
    rel = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
    ns = args.ns.rstrip("/")
    counts = {k: 0 for k in ("muscle_state", "tendon_force", "fibre_states", "control_lattice", "markers",
                             "model_info", "diagnostics")}
    lock = threading.Lock()

    def cb(key):
        def f(_msg):
            with lock:
                counts[key] += 1
        return f

    subs = [
        node.create_subscription(MuscleState, f"{ns}/muscle_state", cb("muscle_state"), qos_profile_sensor_data),
        node.create_subscription(WrenchStamped, f"{ns}/tendon_force", cb("tendon_force"), qos_profile_sensor_data),
        node.create_subscription(FibreStates, f"{ns}/fibre_states", cb("fibre_states"), qos_profile_sensor_data),
        node.create_subscription(ControlLattice, f"{ns}/control_lattice", cb("control_lattice"),
                                 qos_profile_sensor_data),
        node.create_subscription(MarkerArray, f"{ns}/markers", cb("markers"), rel),
        node.create_subscription(ModelInfo, f"{ns}/model_info", cb("model_info"), latched),
        node.create_subscription(DiagnosticArray, "/diagnostics", cb("diagnostics"), rel),
    ]
    assert subs
    ready = False
    last_report = time.monotonic()
    while not stop.is_set():
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        if not ready:
            with lock:
                ready = counts["muscle_state"] > 0 and counts["markers"] > 0
            if ready:
                emit({"event": "ready", "pid": os.getpid(), **counts})
        if now - last_report >= args.report:
            last_report = now
            with lock:
                emit({"event": "status", **counts})
    node.destroy_node()
    rclpy.shutdown()
    return 0


# --------------------------------------------------------------------------- shared memory


class ShmStats:
    """Frames, sessions, sequence gaps and non-finite values seen by a consumer."""

    def __init__(self):
        self.frames = 0
        self.gaps = 0  # frames missing inside a session (sequence jumps)
        self.non_finite = 0  # frames with a NaN/inf anywhere
        self.sessions: list[int] = []
        self.frames_per_session: dict[str, int] = {}
        self.last_seq: int | None = None
        self.last_frame_t: float | None = None
        self.reconnects = 0
        self.layout_changes = 0
        self.errors: list[str] = []
        self.max_silence = 0.0  # longest time between two frames of one session (s)

    def add(self, frame, now: float) -> None:
        import numpy as np

        h = frame.header
        sid = int(h.session_id)
        if not self.sessions or self.sessions[-1] != sid:
            self.sessions.append(sid)
            self.last_seq = None
        elif self.last_frame_t is not None:
            self.max_silence = max(self.max_silence, now - self.last_frame_t)
        seq = int(h.sequence)
        if self.last_seq is not None and seq > self.last_seq + 1:
            self.gaps += seq - self.last_seq - 1
        self.last_seq = seq
        self.last_frame_t = now
        self.frames += 1
        key = str(sid)
        self.frames_per_session[key] = self.frames_per_session.get(key, 0) + 1
        scalars = [h.time, *h.force, h.muscle_tendon_length, h.volume, h.rest_volume, h.volume_error,
                   h.kinetic_energy, h.potential_energy]
        if not (all(math.isfinite(x) for x in scalars) and np.isfinite(frame.control_points).all()
                and all(np.isfinite(frame.fibres[k]).all() for k in frame.fibres.dtype.names)):
            self.non_finite += 1

    def summary(self) -> dict:
        return {"frames": self.frames, "gaps": self.gaps, "non_finite": self.non_finite,
                "sessions": [str(s) for s in self.sessions], "frames_per_session": self.frames_per_session,
                "last_seq": self.last_seq, "reconnects": self.reconnects, "layout_changes": self.layout_changes,
                "max_silence_s": round(self.max_silence, 4), "errors": self.errors[-5:]}


def shm_consumer(args) -> int:
    """Reads every frame of a myolattice shm service (python/myolattice_shm.py) and counts them."""
    sys.path.insert(0, str(ROOT / "python"))
    import iceoryx2 as iox2
    import myolattice_shm as shm

    stop = _stop_flag()
    st = ShmStats()

    def connect():
        deadline = time.monotonic() + args.connect_timeout
        while not stop.is_set():
            try:
                # The library consumer as users run it: iceoryx2 removes dead nodes (e.g. a SIGKILLed
                # consumer holding the last slot) when the consumer's node is created.
                return shm.ShmConsumer(args.service, prefix=args.prefix, root_path=args.root, node_name=args.name)
            except shm.TooManyConsumers as e:
                st.errors.append(f"too many consumers: {e}")
                emit({"event": "error", "reason": str(e)})
            except iox2.PublishSubscribeOpenError:
                pass
            if time.monotonic() > deadline:
                return None
            time.sleep(0.02)
        return None

    consumer = connect()
    if consumer is None:
        emit({"event": "error", "reason": f"shm service {args.service!r} not available"})
        return 1
    emit({"event": "ready", "pid": os.getpid()})
    last_report = time.monotonic()
    silent_since = time.monotonic()
    try:
        while not stop.is_set():
            try:
                f = consumer.wait(timeout=0.05)
            except shm.LayoutChanged:
                st.layout_changes += 1
                continue
            except Exception as e:  # noqa: BLE001 - reopen after an iceoryx2 failure
                st.errors.append(repr(e))
                f = None
                consumer.close()
                consumer = None
                while consumer is None and not stop.is_set():
                    consumer = connect()
                st.reconnects += 1
            now = time.monotonic()
            if f is not None:
                st.add(f, now)
                silent_since = now
            elif args.reopen_after > 0 and now - silent_since > args.reopen_after and consumer is not None:
                # Frames stopped for long: the service may have been recreated under us; reopen it.
                consumer.close()
                consumer = None
                while consumer is None and not stop.is_set():
                    consumer = connect()
                st.reconnects += 1
                silent_since = time.monotonic()
            if now - last_report >= args.report:
                last_report = now
                emit({"event": "status", **st.summary()})
    finally:
        if consumer is not None:
            consumer.close()
    emit({"event": "done", **st.summary()})
    return 0


# --------------------------------------------------------------------------- test-side helpers


class PeerProcess:
    """A peer started as ``python peers.py CMD ...``; its JSON lines are collected by a thread.

    ``kill()`` sends SIGKILL to this PID only; ``stop()`` SIGTERM then SIGKILL (bounded)."""

    def __init__(self, cmd: str, *args, log_path: Path | None = None, env: dict | None = None):
        import subprocess

        self.argv = [sys.executable, str(Path(__file__).resolve()), cmd, *[str(a) for a in args]]
        self._stderr = open(log_path, "wb") if log_path else subprocess.DEVNULL
        self.log_path = log_path
        if env is None:
            from conftest import BASE_ENV

            env = dict(BASE_ENV, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", BASE_ENV.get("ROS_DOMAIN_ID", "0")))
        env = dict(env)
        if "ROS_DOMAIN_ID" in env:  # the peer's conftest import must keep the test's domain
            env["MYOLATTICE_TEST_DOMAIN"] = env["ROS_DOMAIN_ID"]
        # The venv's ROS libraries (librcl_action.so, …) for the peer's loader, as a sourced ROS
        # setup would give; the loader reads LD_LIBRARY_PATH only at process start.
        venv_lib = str(Path(sys.prefix) / "lib")
        ld = env.get("LD_LIBRARY_PATH", "")
        if venv_lib not in ld.split(os.pathsep):
            env["LD_LIBRARY_PATH"] = os.pathsep.join([venv_lib] + ([ld] if ld else []))
        self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=self._stderr, text=True,
                                     env=env, cwd=ROOT)
        self.pid = self.proc.pid
        self.lines: list[dict] = []
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        for line in self.proc.stdout:
            try:
                obj = json.loads(line)
            except ValueError:
                continue
            with self._lock:
                self.lines.append(obj)

    def events(self, kind: str | None = None) -> list[dict]:
        with self._lock:
            return [x for x in self.lines if kind is None or x.get("event") == kind]

    def last(self, kind: str = "status") -> dict | None:
        ev = self.events(kind)
        return ev[-1] if ev else None

    def stderr(self) -> str:
        if self.log_path is None or not self.log_path.exists():
            return ""
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def wait_ready(self, timeout: float) -> dict:
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            r = self.events("ready")
            if r:
                return r[0]
            err = self.events("error")
            if err or not self.alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"peer {self.argv[2]} not ready after {timeout} s (rc {self.proc.poll()}): "
                             f"{self.events()[-5:]}\n{self.stderr()[-3000:]}")

    def kill(self) -> int:
        if self.proc.poll() is None:
            os.kill(self.pid, signal.SIGKILL)
        rc = self.proc.wait(timeout=10)
        self._thread.join(timeout=5)
        return rc

    def stop(self, timeout: float = 10.0) -> int:
        import subprocess

        if self.proc.poll() is None:
            os.kill(self.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        self._thread.join(timeout=5)
        if hasattr(self._stderr, "close"):
            self._stderr.close()
        return self.proc.returncode


class PrivateNode:
    """An rclpy node (default context, rclpy already initialised) with its own executor thread.

    ``close()`` stops the thread *before* destroying the node: destroying a subscription
    while another thread's executor waits on it raises ``InvalidHandle`` in that thread,
    which would kill a shared session spinner. Tests therefore never destroy single
    entities; everything goes with the node."""

    _count = 0

    def __init__(self, name: str):
        import rclpy
        import rclpy.executors

        PrivateNode._count += 1
        self.node = rclpy.create_node(f"{name}_{os.getpid()}_{PrivateNode._count}")
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self._stop.set()
        self.thread.join(timeout=5)
        self.executor.remove_node(self.node)
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()


class ShmSandbox:
    """A private iceoryx2 prefix and short root folder; ``cleanup()`` removes what is left."""

    def __init__(self, tag: str):
        self.prefix = f"myo{tag}{os.getpid()}x{time.monotonic_ns() % 100000}_"
        # Short on purpose: iceoryx2 puts Unix sockets under it (sun_path <= 107 bytes).
        self.root = Path("/tmp") / (self.prefix + "iox2")

    def node_params(self) -> list[str]:
        return ["-p", "shm.enable:=true", "-p", f"shm.prefix:={self.prefix}", "-p", f"shm.root_path:={self.root}"]

    def shm_files(self) -> list[str]:
        return [f for f in os.listdir("/dev/shm") if f.startswith(self.prefix)]

    def cleanup(self) -> list[str]:
        import shutil

        left = self.shm_files()
        for f in left:
            try:
                os.unlink(os.path.join("/dev/shm", f))
            except FileNotFoundError:
                pass
        shutil.rmtree(self.root, ignore_errors=True)
        return left


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("activation-pub")
    a.add_argument("--topic", required=True)
    a.add_argument("--value", type=float, default=0.8)
    a.add_argument("--rate", type=float, default=100.0)
    a.add_argument("--toggle", action="store_true", help="alternate excitation 0 and 1 at --rate")
    a.add_argument("--name", default="activation_peer")
    a.add_argument("--match-timeout", type=float, default=30.0)
    a.add_argument("--report", type=float, default=0.5)
    s = sub.add_parser("subscriber")
    s.add_argument("--ns", required=True)
    s.add_argument("--name", default="subscriber_peer")
    s.add_argument("--report", type=float, default=0.5)
    c = sub.add_parser("shm-consumer")
    c.add_argument("--service", required=True)
    c.add_argument("--prefix", default=None)
    c.add_argument("--root", default=None)
    c.add_argument("--name", default="myolattice_fault_consumer")
    c.add_argument("--connect-timeout", type=float, default=30.0)
    c.add_argument("--reopen-after", type=float, default=0.0,
                   help="reopen the service after this many seconds without a frame (0: never)")
    c.add_argument("--report", type=float, default=0.2)
    args = p.parse_args(argv)
    return {"activation-pub": activation_pub, "subscriber": subscriber, "shm-consumer": shm_consumer}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
