"""Process-level faults the node survives (issue 8, point 3).

Inside the isolated network namespace (scripts/netns-run), each test runs
``myolattice node`` and peers as separate OS processes (tests/python/peers.py) and
SIGKILLs one of them by PID mid-stream:

* the activation publisher: the stale-input path takes over (excitation decays to 0,
  /diagnostics WARN with ``input_stale`` true), the node keeps running;
* a subscriber of every topic (reliable ones included): the node keeps publishing at
  rate to another subscriber, nothing fatal in its log;
* a shared-memory consumer: the node keeps publishing, a new consumer connects (into
  the dead one's slot: ``shm.max_subscribers`` 1) and receives frames;
* the node itself, then restarted with the same name: an rclpy subscriber and
  publisher and two shared-memory consumers (Python and the Rust example) keep
  running and resume without being restarted.

Every shared-memory test has its own iceoryx2 prefix and root folder and removes
what is left in /dev/shm and the root folder.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from conftest import BIN, DOMAIN_ID, NodeProcess, require_binary, require_netns, wait_until
from peers import PeerProcess, PrivateNode, ShmSandbox

pytest.importorskip("iceoryx2")


class Collector:
    """(receive time, message) of one subscription, thread-safe."""

    def __init__(self, node, msg_type, topic, qos):
        self.items: list = []
        self.lock = threading.Lock()
        self.node = node
        self.sub = node.create_subscription(msg_type, topic, self._cb, qos)

    def _cb(self, msg):
        with self.lock:
            self.items.append((time.monotonic(), msg))

    def msgs(self):
        with self.lock:
            return [m for _, m in self.items]

    def timed(self):
        with self.lock:
            return list(self.items)

    def since(self, t):
        with self.lock:
            return [m for tt, m in self.items if tt >= t]


def qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    return {
        "sensor": qos_profile_sensor_data,
        "reliable": QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST),
        "latched": QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                              history=HistoryPolicy.KEEP_LAST),
    }


@pytest.fixture
def peer(rclpy_node):
    """This test's own rclpy node and executor thread (the session's rclpy_node only initialises
    rclpy); its subscriptions and publishers go with it at teardown (PrivateNode)."""
    p = PrivateNode("fault_peer")
    yield p.node
    p.close()


def stamp_ns(h) -> int:
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def level_of(status) -> int:
    return status.level[0] if isinstance(status.level, (bytes, bytearray)) else int(status.level)


def last_status(diag: Collector, name: str, since: float = 0.0):
    """The newest DiagnosticStatus named `name` (received after `since`) and its values."""
    for t, d in reversed(diag.timed()):
        if t < since:
            break
        for st in d.status:
            if st.name == name:
                return st, {kv.key: kv.value for kv in st.values}
    return None


def node_env() -> dict:
    env = dict(os.environ)
    env.setdefault("RUST_LOG", "info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn")
    env.setdefault("ROS_DISTRO", "jazzy")
    env["ROS_DOMAIN_ID"] = str(DOMAIN_ID)
    return env


def fatal_lines(log: str) -> list[str]:
    return [ln for ln in log.splitlines() if "panicked" in ln or " ERROR " in ln or "fatal" in ln.lower()]


@pytest.fixture
def procs(tmp_path):
    """Registry of every process a test starts; all are stopped by PID at teardown."""
    nodes: list[NodeProcess] = []
    peers: list[PeerProcess] = []
    others: list[subprocess.Popen] = []

    class P:
        def node(self, ns, name, *ros_args, tag="node"):
            argv = [str(BIN), "node", "--ros-args", "-r", f"__ns:={ns}", "-r", f"__node:={name}", *ros_args]
            p = NodeProcess(argv, tmp_path / f"{tag}-{len(nodes)}.log", node_env())
            nodes.append(p)
            return p

        def peer(self, cmd, *args, tag="peer"):
            p = PeerProcess(cmd, *args, log_path=tmp_path / f"{tag}-{len(peers)}.log")
            peers.append(p)
            return p

        def popen(self, argv, stdout):
            p = subprocess.Popen(argv, stdout=stdout, stderr=subprocess.STDOUT)
            others.append(p)
            return p

    yield P()
    for p in peers:
        p.stop()
    for p in others:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)
    for n in nodes:
        n.stop()


@pytest.fixture
def sandbox():
    sb = ShmSandbox("flt")
    yield sb
    left = sb.cleanup()
    print(f"[faults] removed leftover /dev/shm files {left} and {sb.root}")
    assert not sb.shm_files() and not sb.root.exists()


# --------------------------------------------------------------------------- activation publisher killed


def test_activation_publisher_killed_input_goes_stale(procs, peer):
    require_netns()
    require_binary()
    from diagnostic_msgs.msg import DiagnosticArray
    from myolattice.msg import MuscleState

    ns, name = "/flt_pub", "soleus"
    timeout, decay = 0.5, 0.05
    node = procs.node(ns, name, "-p", "shm.enable:=false", "-p", "diagnostics_rate:=5.0",
                      "-p", f"input_timeout:={timeout}", "-p", f"stale_decay_time:={decay}")
    q = qos()
    states = Collector(peer, MuscleState, f"{ns}/muscle_state", q["sensor"])
    diag = Collector(peer, DiagnosticArray, "/diagnostics", q["reliable"])
    status_name = f"{ns}/{name}: simulation"
    pub = procs.peer("activation-pub", "--topic", f"{ns}/activation", "--value", 0.8, "--rate", 100, tag="actpub")
    pub.wait_ready(40)
    wait_until(lambda: [m for m in states.msgs()[-50:] if m.mean_excitation == pytest.approx(0.8)
                        and m.mean_activation > 0.7], 20, "excitation 0.8 applied and activation risen", proc=node)
    st = wait_until(lambda: last_status(diag, status_name), 10, "diagnostics", proc=node)
    assert st[1]["input_stale"] == "false" and level_of(st[0]) == 0, (st[0].message, st[1])
    sent_before = wait_until(lambda: (pub.last() or {}).get("sent", 0), 5, "publisher status")

    t_kill_wall = time.time_ns()
    t_kill = time.monotonic()
    assert pub.kill() == -signal.SIGKILL

    # Within input_timeout + a few decay times the excitation is ~0 (0.8 e^-5 < 0.006 after 5 tau).
    wait_until(lambda: [m for m in states.since(t_kill) if m.mean_excitation < 0.01], timeout + 10 * decay + 3,
               "excitation decayed to 0 after the publisher died", proc=node)
    # activation (tau_d 60 ms) follows: bounded wait for it, not a fixed sleep
    # the checks below need states stamped past timeout + 6 decay times after the kill
    t_late_ns = t_kill_wall + int((timeout + 0.2 + 6 * decay) * 1e9)
    wait_until(lambda: [m for m in states.since(t_kill) if stamp_ns(m.header) > t_late_ns and m.mean_activation < 0.1],
               5, "activation following the excitation to 0", proc=node)
    after = [m for m in states.msgs() if stamp_ns(m.header) >= t_kill_wall - 20_000_000]
    assert len(after) > 100, "muscle_state keeps flowing"
    exc = [(stamp_ns(m.header) - t_kill_wall) * 1e-9 for m in after], [m.mean_excitation for m in after]
    # Held until the timeout (last command <= 10 ms before the kill): still 0.8 for 0.4 s.
    held = [e for t, e in zip(*exc) if t < timeout - 0.1]
    assert held and all(e == pytest.approx(0.8) for e in held), held[-5:]
    # Then it decays monotonically, exponentially with stale_decay_time, to ~0.
    decaying = [(t, e) for t, e in zip(*exc) if 0.05 < e < 0.7]
    assert all(b[1] <= a[1] + 1e-12 for a, b in zip(decaying, decaying[1:]))
    if len(decaying) >= 2:
        (t1, e1), (t2, e2) = decaying[0], decaying[-1]
        if t2 - t1 > 0.02:
            tau = (t2 - t1) / math.log(e1 / e2)
            assert tau == pytest.approx(decay, rel=0.3), (tau, decaying[:3], decaying[-3:])
    late = [e for t, e in zip(*exc) if t > timeout + 0.1 + 6 * decay]
    assert late and max(late) < 0.01, late[:5]
    assert after[-1].mean_activation < 0.1, after[-1].mean_activation

    # /diagnostics: WARN, input_stale true, one stale event.
    def stale_diag():
        s = last_status(diag, status_name, since=t_kill)
        return s if s and s[1]["input_stale"] == "true" else None

    st, values = wait_until(stale_diag, 5, "input_stale in diagnostics", proc=node)
    assert level_of(st) == 1, (level_of(st), st.message)  # WARN
    assert "stale" in st.message
    assert int(values["stale_events"]) == 1
    assert int(values["step_errors"]) == 0 and int(values["non_finite_states"]) == 0
    assert "no activation command for 0.5 s" in node.log()
    # The node keeps running and publishing.
    n0 = len(states.msgs())
    time.sleep(1.0)
    assert node.alive() and len(states.msgs()) - n0 > 200
    assert not fatal_lines(node.log()), fatal_lines(node.log())
    print(f"\n[faults] activation publisher SIGKILLed after {sent_before}+ commands: excitation held "
          f"{max(t for t, e in zip(*exc) if e == pytest.approx(0.8)):.3f} s, < 0.01 from "
          f"{min(t for t, e in zip(*exc) if t > 0 and e < 0.01):.3f} s, diagnostics WARN '{st.message}'")


# --------------------------------------------------------------------------- subscriber killed


def test_subscriber_killed_node_keeps_publishing(procs, peer):
    require_netns()
    require_binary()
    from diagnostic_msgs.msg import DiagnosticArray
    from myolattice.msg import MuscleState
    from visualization_msgs.msg import MarkerArray

    ns, name = "/flt_sub", "soleus"
    node = procs.node(ns, name, "-p", "shm.enable:=false", "-p", "diagnostics_rate:=2.0", "-p", "input_timeout:=0.0")
    q = qos()
    states = Collector(peer, MuscleState, f"{ns}/muscle_state", q["sensor"])
    markers = Collector(peer, MarkerArray, f"{ns}/markers", q["reliable"])
    diag = Collector(peer, DiagnosticArray, "/diagnostics", q["reliable"])
    status_name = f"{ns}/{name}: simulation"
    victim = procs.peer("subscriber", "--ns", ns, tag="victim")
    victim.wait_ready(40)
    wait_until(lambda: len(markers.msgs()) > 3 and len(states.msgs()) > 500, 30, "our own streams", proc=node)
    # Baseline: the victim receives every stream (reliable ones included).
    wait_until(lambda: (victim.last() or {}).get("diagnostics", 0) > 0, 10, "victim receives diagnostics")
    time.sleep(2.0)
    base = victim.last()
    assert all(base[k] > 0 for k in ("muscle_state", "tendon_force", "fibre_states", "control_lattice",
                                      "markers", "model_info", "diagnostics")), base
    d0 = last_status(diag, status_name)[1]

    t_kill = time.monotonic()
    assert victim.kill() == -signal.SIGKILL
    watch = 8.0
    time.sleep(watch)
    st, d1 = last_status(diag, status_name)
    assert node.alive()
    # Our subscriber kept receiving: no stall longer than 0.5 s, rate kept.
    recv = [t for t, _ in states.timed() if t >= t_kill]
    gaps = [b - a for a, b in zip([t_kill] + recv, recv)]
    # (our own reception on a loaded machine: generous; the node's counters below are exact)
    assert recv and max(gaps) < 1.0, f"muscle_state stalled {max(gaps):.3f} s after the subscriber died"
    assert len(recv) > 0.5 * 1000 * watch, f"{len(recv)} muscle_state in {watch} s"
    mk = [t for t, _ in markers.timed() if t >= t_kill]
    assert len(mk) > 0.5 * 10 * watch, f"{len(mk)} markers (reliable, 10 Hz) in {watch} s"
    # The node's own counters: published at 1 kHz, no publish errors, lag bounded.
    dt_s = (int(d1["steps"]) - int(d0["steps"])) / 1000.0  # simulated seconds between the snapshots
    published = int(d1["published_muscle_state"]) - int(d0["published_muscle_state"])
    assert published == int(d1["steps"]) - int(d0["steps"]) and dt_s > watch - 1.0, (published, dt_s)
    assert int(d1["publish_errors"]) == int(d0["publish_errors"])
    assert float(d1["max_lag_ms"]) < 200.0, d1["max_lag_ms"]
    assert level_of(st) == 0, st.message
    assert not fatal_lines(node.log()), fatal_lines(node.log())
    print(f"\n[faults] subscriber SIGKILLed: node published {published} muscle_state in {dt_s:.1f} s of steps; "
          f"we received {len(recv)} muscle_state (max gap {max(gaps) * 1e3:.1f} ms) and {len(mk)} markers "
          f"in {watch} s; skipped steps {d0['skipped_steps']} -> {d1['skipped_steps']}")


# --------------------------------------------------------------------------- shm consumer killed


def test_shm_consumer_sigkilled_new_consumer_takes_its_slot(procs, peer, sandbox):
    require_netns()
    require_binary()
    from diagnostic_msgs.msg import DiagnosticArray
    from myolattice.msg import MuscleState

    ns, name = "/flt_shm", "soleus"
    node = procs.node(ns, name, *sandbox.node_params(), "-p", "shm.max_subscribers:=1", "-p", "diagnostics_rate:=2.0",
                      "-p", "input_timeout:=0.0", "-p", "marker_rate:=0.0")
    q = qos()
    states = Collector(peer, MuscleState, f"{ns}/muscle_state", q["sensor"])
    diag = Collector(peer, DiagnosticArray, "/diagnostics", q["reliable"])
    status_name = f"{ns}/{name}: simulation"
    service = f"{ns}/{name}/shm_state"
    args = ("--service", service, "--prefix", sandbox.prefix, "--root", sandbox.root)
    wait_until(lambda: "shared memory: iceoryx2 service" in node.log(), 30, "node's shm publisher", proc=node)
    first = procs.peer("shm-consumer", *args, "--name", "victim", tag="shm-victim")
    first.wait_ready(30)
    wait_until(lambda: (first.last() or {}).get("frames", 0) > 200, 15, "frames to the first consumer", proc=node)
    before = first.last()
    assert first.kill() == -signal.SIGKILL
    t_kill = time.monotonic()
    # The node keeps publishing (DDS and shm) with the dead consumer's port still registered.
    time.sleep(1.0)
    assert node.alive()
    assert len(states.since(t_kill + 0.5)) > 200, "muscle_state keeps flowing after the consumer died"
    # A new consumer gets the only slot (max_subscribers 1): the dead one is cleaned up.
    second = procs.peer("shm-consumer", *args, "--name", "successor", tag="shm-successor")
    second.wait_ready(30)
    wait_until(lambda: (second.last() or {}).get("frames", 0) > 500, 15, "frames to the new consumer", proc=node)
    after = second.last()
    assert after["sessions"] == before["sessions"], "same publisher session: the node was not restarted"
    assert after["non_finite"] == 0 and before["non_finite"] == 0
    assert not [e for e in after["errors"] if "too many" in e], after["errors"]
    st, values = wait_until(lambda: last_status(diag, status_name, since=time.monotonic() - 0.6), 5,
                            "fresh diagnostics", proc=node)
    assert values["shm_enabled"] == "true" and int(values["shm_errors"]) == 0, values
    assert int(values["step_errors"]) == 0 and level_of(st) == 0, st.message
    assert not fatal_lines(node.log()), fatal_lines(node.log())
    print(f"\n[faults] shm consumer SIGKILLed after {before['frames']} frames (seq {before['last_seq']}); "
          f"successor received {after['frames']} frames up to seq {after['last_seq']} "
          f"({after['gaps']} gaps), same session {after['sessions'][0]}")


# --------------------------------------------------------------------------- node killed and restarted


def rust_consumer_bin() -> Path | None:
    p = BIN.parent / "examples" / "shm_consumer"
    return p if p.exists() else None


def parse_rust_consumer(path: Path) -> list[tuple[int, float]]:
    """(sequence, time) of every frame line the Rust example printed."""
    out = []
    for ln in path.read_text(errors="replace").splitlines():
        parts = ln.split()
        if len(parts) > 4 and parts[0] == "seq" and parts[2] == "t":
            try:
                out.append((int(parts[1]), float(parts[3])))
            except ValueError:
                pass
    return out


def test_node_sigkilled_and_restarted_peers_resume(procs, peer, sandbox, tmp_path):
    require_netns()
    require_binary()
    from myolattice.msg import ActivationCommand, ModelInfo, MuscleState

    ns, name = "/flt_restart", "soleus"
    ros_args = (*sandbox.node_params(), "-p", "diagnostics_rate:=2.0", "-p", "input_timeout:=0.0")
    q = qos()
    n = peer
    states = Collector(n, MuscleState, f"{ns}/muscle_state", q["sensor"])
    infos = Collector(n, ModelInfo, f"{ns}/model_info", q["latched"])
    pub = n.create_publisher(ActivationCommand, f"{ns}/activation", q["reliable"])
    stop_cmd = threading.Event()

    def command_loop():  # one long-lived publisher across the restart
        while not stop_cmd.is_set():
            pub.publish(ActivationCommand(excitation=[0.5]))
            stop_cmd.wait(0.02)

    cmd_thread = threading.Thread(target=command_loop, daemon=True)
    service = f"{ns}/{name}/shm_state"
    try:
        first = procs.node(ns, name, *ros_args, tag="first")
        wait_until(lambda: "shared memory: iceoryx2 service" in first.log(), 30, "node's shm publisher", proc=first)
        py = procs.peer("shm-consumer", "--service", service, "--prefix", sandbox.prefix, "--root", sandbox.root,
                        tag="shm-py")
        py.wait_ready(30)
        rust = None
        rust_out = tmp_path / "rust-consumer.out"
        rbin = rust_consumer_bin()
        if rbin is not None:
            rust = procs.popen([str(rbin), "--service", service, "--prefix", sandbox.prefix, "--root", str(sandbox.root),
                                "--timeout", "60"], stdout=open(rust_out, "wb"))
        cmd_thread.start()
        wait_until(lambda: [m for m in states.msgs()[-20:] if m.mean_excitation == pytest.approx(0.5)], 30,
                   "commands reach the first node", proc=first)
        wait_until(lambda: infos.msgs(), 10, "model_info of the first node", proc=first)
        wait_until(lambda: (py.last() or {}).get("frames", 0) > 200, 15, "shm frames (Python)", proc=first)
        if rust is not None:
            wait_until(lambda: len(parse_rust_consumer(rust_out)) > 200, 15, "shm frames (Rust)", proc=first)
        session1 = py.last()["sessions"][-1]
        first_steps = max(m.step for m in states.msgs())

        # SIGKILL the node: no clean-up of DDS or iceoryx2 resources.
        first.stop(signal.SIGKILL)
        assert first.proc.returncode == -signal.SIGKILL
        t_kill = time.monotonic()
        time.sleep(1.0)
        n_states_dead = len(states.msgs())
        time.sleep(0.5)
        assert len(states.msgs()) == n_states_dead, "nothing published while the node is dead"
        assert py.alive() and (rust is None or rust.poll() is None), "consumers survive the publisher's death"
        n_infos = len(infos.msgs())
        rust_before = len(parse_rust_consumer(rust_out)) if rust is not None else 0

        second = procs.node(ns, name, *ros_args, tag="second")
        t_restart = time.monotonic()
        wait_until(lambda: "shared memory: iceoryx2 service" in second.log(), 30, "restarted shm publisher",
                   proc=second)
        assert "removed stale resources of 1 dead iceoryx2 node" in second.log(), second.log()[-3000:]
        # DDS: the same rclpy subscriber and publisher, never recreated, see the new node.
        # (nothing arrives while the node is dead, checked above: every state received from here on is the
        # new node's; its step count restarted, so it is below the seconds since the restart x 1000)
        def from_second():
            return [(t, m) for t, m in states.timed() if t >= t_restart and m.step <= (t - t_restart) * 1000 + 100
                    and m.mean_excitation == pytest.approx(0.5)]

        new_states = wait_until(from_second, 30, "states of the restarted node, driven by the old publisher",
                                proc=second)
        t_dds = new_states[0][0] - t_restart
        wait_until(lambda: len(infos.msgs()) > n_infos, 15, "latched model_info of the restarted node", proc=second)
        # Shared memory: the same consumer processes continue with the new session.
        def py_resumed():
            s = py.last()
            return s if len(s["sessions"]) >= 2 and s["frames_per_session"].get(s["sessions"][-1], 0) > 500 else None

        s = wait_until(py_resumed, 20, "Python consumer receives the restarted node's frames", proc=second)
        assert new_states
        assert s["sessions"][0] == session1 and s["sessions"][-1] != session1
        assert s["non_finite"] == 0
        assert py.alive(), "the Python consumer was not restarted"
        if rust is not None:
            def rust_resumed():
                rows = parse_rust_consumer(rust_out)[rust_before:]
                resets = [i for i, (a, b) in enumerate(zip(rows, rows[1:])) if b[0] < a[0]]
                return rows if (resets or (rows and rows[0][0] < 1000)) and len(rows) > 500 else None

            wait_until(rust_resumed, 20, "Rust consumer receives the restarted node's frames", proc=second)
            assert rust.poll() is None, "the Rust consumer was not restarted"
        assert not fatal_lines(second.log()), fatal_lines(second.log())
        print(f"\n[faults] node SIGKILLed at step {first_steps} and restarted: DDS states again after "
              f"{t_dds:.1f} s of the restart, model_info "
              f"{len(infos.msgs())} received; Python consumer sessions {s['sessions']} frames "
              f"{s['frames_per_session']} reconnects {s['reconnects']}; Rust consumer "
              f"{'ran' if rust is not None else 'not built'}; dead for {t_restart - t_kill:.1f} s")
    finally:
        stop_cmd.set()
        if cmd_thread.is_alive():
            cmd_thread.join(timeout=5)
