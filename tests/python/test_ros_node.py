"""Interop tests of `myolattice node` against a real Jazzy peer (rclpy on Fast DDS from PyPI).

Every test here runs only inside an isolated loopback-only network namespace
(scripts/netns-run; see conftest.require_netns). The repo's own interface package
is colcon-built once per session (conftest.ros_ws) and its generated types are
used by the peer.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import threading
import time

import pytest

from conftest import BIN, INSTALL, ROOT, require_binary, require_netns, wait_until

NS = "/itest"


class Collector:
    """Thread-safe list of (receive time, message) from one subscription."""

    def __init__(self, node, msg_type, topic, qos, raw=False):
        self.items = []
        self.lock = threading.Lock()
        self.sub = node.create_subscription(msg_type, topic, self._cb, qos, raw=raw)
        self.node = node

    def _cb(self, msg):
        with self.lock:
            self.items.append((time.monotonic(), msg))

    def msgs(self):
        with self.lock:
            return [m for _, m in self.items]

    def since(self, t):
        with self.lock:
            return [m for tt, m in self.items if tt >= t]

    def clear(self):
        with self.lock:
            self.items.clear()

    def close(self):
        self.node.destroy_subscription(self.sub)


def qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    return {
        "sensor": qos_profile_sensor_data,
        "reliable": QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST),
        "latched": QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                              history=HistoryPolicy.KEEP_LAST),
    }


def stamp_ns(h):
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def all_finite(values):
    return all(math.isfinite(float(v)) for v in values)


@pytest.fixture
def running(node_proc, rclpy_node):
    """A node in namespace /itest named `soleus`, with the peer's subscriptions to every output."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from myolattice.msg import ActivationCommand, ControlLattice, FibreStates, ModelInfo, MuscleState
    from std_msgs.msg import Float64MultiArray
    from visualization_msgs.msg import MarkerArray

    q = qos()
    p = node_proc(ros_args=["-r", f"__ns:={NS}", "-r", "__node:=soleus", "-p", "marker_rate:=5.0",
                            "-p", "input_timeout:=0.4", "-p", "diagnostics_rate:=5.0"])
    n = rclpy_node
    c = {
        "state": Collector(n, MuscleState, f"{NS}/muscle_state", q["sensor"]),
        "wrench": Collector(n, WrenchStamped, f"{NS}/tendon_force", q["sensor"]),
        "fibres": Collector(n, FibreStates, f"{NS}/fibre_states", q["sensor"]),
        "lattice": Collector(n, ControlLattice, f"{NS}/control_lattice", q["sensor"]),
        "markers": Collector(n, MarkerArray, f"{NS}/markers", q["reliable"]),
        "info": Collector(n, ModelInfo, f"{NS}/model_info", q["latched"]),
        "diag": Collector(n, DiagnosticArray, "/diagnostics", q["reliable"]),
    }
    pubs = {
        "cmd": n.create_publisher(ActivationCommand, f"{NS}/activation", q["reliable"]),
        "arr": n.create_publisher(Float64MultiArray, f"{NS}/activation_array", q["reliable"]),
    }
    # Discovery (Fast DDS announces every ~3 s) and first messages.
    wait_until(lambda: len(c["state"].msgs()) > 10, 30, "first muscle_state messages", proc=p)
    wait_until(lambda: c["info"].msgs(), 20, "latched model_info", proc=p)
    wait_until(lambda: n.count_subscribers(f"{NS}/activation") > 0 and pubs["cmd"].get_subscription_count() > 0,
               20, "node's activation subscription matched", proc=p)
    yield p, c, pubs
    for col in c.values():
        col.close()
    for pub in pubs.values():
        n.destroy_publisher(pub)


def diag_values(c):
    ds = c["diag"].msgs()
    for d in reversed(ds):
        for st in d.status:
            if "soleus" in st.name:
                return {kv.key: kv.value for kv in st.values}, st
    return None


def send(pubs, values, names=()):
    from myolattice.msg import ActivationCommand

    m = ActivationCommand()
    m.group_names = list(names)
    m.excitation = [float(v) for v in values]
    pubs["cmd"].publish(m)


def test_graph_topics_and_types(running, rclpy_node):
    p, c, _ = running
    n = rclpy_node
    wait_until(lambda: ("soleus", NS) in n.get_node_names_and_namespaces(), 20, "node in the ROS graph", proc=p)
    expected = {
        f"{NS}/muscle_state": "myolattice/msg/MuscleState",
        f"{NS}/tendon_force": "geometry_msgs/msg/WrenchStamped",
        f"{NS}/fibre_states": "myolattice/msg/FibreStates",
        f"{NS}/control_lattice": "myolattice/msg/ControlLattice",
        f"{NS}/markers": "visualization_msgs/msg/MarkerArray",
        f"{NS}/model_info": "myolattice/msg/ModelInfo",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }

    def pubs_ok():
        got = dict(n.get_publisher_names_and_types_by_node("soleus", NS))
        return all(expected[t] in got.get(t, []) for t in expected) and got

    got = wait_until(pubs_ok, 20, "node's publishers in the graph", proc=p)
    subs = wait_until(lambda: dict(n.get_subscriber_names_and_types_by_node("soleus", NS)), 10, "subscribers")
    assert "myolattice/msg/ActivationCommand" in subs[f"{NS}/activation"]
    assert "std_msgs/msg/Float64MultiArray" in subs[f"{NS}/activation_array"]
    srvs = dict(n.get_service_names_and_types_by_node("soleus", NS))
    assert "myolattice/srv/Reset" in srvs.get(f"{NS}/soleus/reset", []), srvs
    assert "rcl_interfaces/srv/SetParameters" in srvs.get(f"{NS}/soleus/set_parameters", []), srvs
    assert got


def test_activation_step_raises_force_and_topics_agree(running):
    p, c, pubs = running
    t_rest = time.monotonic()
    send(pubs, [0.0])
    # at rest: states at excitation 0 (≥ 100 of them, 0.1 s at 1 kHz), bounded
    rest = wait_until(lambda: (lambda r: r if len(r) >= 100 else None)(
        [m for m in c["state"].since(t_rest) if m.mean_excitation == 0.0]), 5, "muscle_state at rest", proc=p)
    info = c["info"].msgs()[-1]
    n_fibres = len(info.fibre_group)
    assert n_fibres > 0 and len(info.group_names) >= 1
    f0 = max(m.tendon_force for m in rest)
    t_step = time.monotonic()
    for _ in range(10):
        send(pubs, [1.0])
        time.sleep(0.05)
    after = wait_until(lambda: [m for m in c["state"].since(t_step) if m.mean_activation > 0.8], 5,
                       "activation rising to 0.8", proc=p)
    # then nearly full activation (τa 15 ms: 0.8 → 0.95 in ≈ 30 ms), bounded
    wait_until(lambda: [m for m in c["state"].since(t_step) if m.mean_activation > 0.95], 5,
               "activation rising to 0.95", proc=p)
    late = c["state"].since(t_step)
    f1 = max(m.tendon_force for m in late)
    assert f1 > 1.5 * f0 + 1.0, f"force rose from {f0} N to {f1} N"
    # Activation first-order dynamics: monotone rise after the step, excitation 1.
    acts = [m.mean_activation for m in late]
    assert acts[-1] >= acts[0]
    assert all(m.mean_excitation == pytest.approx(1.0) for m in after)
    # Every number finite.
    for m in late:
        assert all_finite([m.tendon_force, m.volume, m.volume_error, m.force.x, m.force.y, m.force.z,
                           m.muscle_tendon_length, m.kinetic_energy, m.potential_energy])
        assert m.tendon_force == pytest.approx(math.sqrt(m.force.x ** 2 + m.force.y ** 2 + m.force.z ** 2), rel=1e-12)
    # Cross-topic consistency at equal stamps: the values are those of one simulated step.
    states = {stamp_ns(m.header): m for m in c["state"].msgs()}
    wrenches = {stamp_ns(m.header): m for m in c["wrench"].msgs()}
    matched = 0
    for fs in c["fibres"].since(t_step):
        s = states.get(stamp_ns(fs.header))
        if s is None:
            continue
        assert len(fs.activation) == n_fibres
        for arr in (fs.length, fs.velocity, fs.pennation, fs.excitation, fs.activation, fs.active_force, fs.passive_force):
            assert len(arr) == n_fibres and all_finite(arr)
        assert sum(fs.activation) / n_fibres == pytest.approx(s.mean_activation, abs=1e-12)
        assert sum(fs.excitation) / n_fibres == pytest.approx(s.mean_excitation, abs=1e-12)
        matched += 1
    assert matched >= 3, "fibre_states and muscle_state share stamps"
    both = [k for k in states if k in wrenches]
    assert len(both) > 50
    for k in both[-50:]:
        assert wrenches[k].wrench.force.x == states[k].force.x
        assert wrenches[k].header.frame_id == states[k].header.frame_id == "muscle"
    lat = c["lattice"].msgs()[-1]
    assert list(lat.sizes) == list(info.sizes)
    assert len(lat.points) == info.sizes[0] * info.sizes[1] * info.sizes[2]
    assert list(lat.degrees) == list(info.degrees)
    assert len(info.knots_u) == info.sizes[0] + info.degrees[0] + 1
    # Markers: fibre line strips and the lattice points, at the lower rate.
    mk = wait_until(lambda: c["markers"].msgs(), 5, "markers", proc=p)[-1]
    kinds = {(m.ns, m.type) for m in mk.markers}
    assert ("fibres", 4) in kinds and ("lattice", 8) in kinds
    lattice_marker = [m for m in mk.markers if m.ns == "lattice"][0]
    assert len(lattice_marker.points) == len(lat.points)
    # Rates: markers much rarer than states.
    assert len(c["markers"].msgs()) * 20 < len(c["state"].msgs())
    # Stamps strictly increase, spaced by dt multiples.
    st = [stamp_ns(m.header) for m in c["state"].msgs()[-200:]]
    assert all(b > a for a, b in zip(st, st[1:]))
    assert all((b - a) % round(info.dt * 1e9) == 0 for a, b in zip(st, st[1:]))


def test_float64multiarray_and_bad_input_counters(running):
    from std_msgs.msg import Float64MultiArray

    p, c, pubs = running
    info = c["info"].msgs()[-1]
    groups = list(info.group_names)
    m = Float64MultiArray()
    m.data = [0.5]
    pubs["arr"].publish(m)
    wait_until(lambda: [s for s in c["state"].msgs()[-20:] if s.mean_excitation == pytest.approx(0.5)], 5,
               "Float64MultiArray excitation 0.5 applied", proc=p)
    send(pubs, [float("nan")])
    send(pubs, [float("inf")] * len(groups))
    send(pubs, [0.1] * (len(groups) + 2))
    send(pubs, [7.0])
    send(pubs, [0.2], names=["no_such_group"])
    wait_until(lambda: [s for s in c["state"].msgs()[-20:] if s.mean_excitation == pytest.approx(1.0)], 5,
               "clamped 7.0 -> 1.0", proc=p)

    def counters():
        d = diag_values(c)
        if not d:
            return None
        v, _ = d
        ok = (int(v["rejected_non_finite"]) >= 2 and int(v["rejected_wrong_length"]) >= 1
              and int(v["clamped_out_of_range"]) >= 1 and int(v["rejected_unknown_group"]) >= 1)
        return v if ok else None

    v = wait_until(counters, 5, "bad-input counters in /diagnostics", proc=p)
    assert int(v["commands_received"]) >= 6
    # Stale input: no command for input_timeout (0.4 s) -> excitation decays to 0.
    t = time.monotonic()
    wait_until(lambda: [s for s in c["state"].since(t) if s.mean_excitation < 1e-6], 5, "stale decay to 0", proc=p)
    _, status = wait_until(lambda: (lambda d: d if d and d[0]["input_stale"] == "true" else None)(diag_values(c)), 5,
                           "stale flag in diagnostics", proc=p)
    level = status.level[0] if isinstance(status.level, (bytes, bytearray)) else int(status.level)
    assert level >= 1, status  # WARN (stale) or ERROR if the mechanics also faulted
    # No NaN was ever published.
    for s in c["state"].msgs():
        assert all_finite([s.tendon_force, s.mean_excitation, s.mean_activation, s.volume])
    assert p.alive()
    assert "rejected" in p.log()


def test_burst_is_coalesced(running):
    p, c, pubs = running
    for i in range(50):
        send(pubs, [i / 49.0])
    wait_until(lambda: [s for s in c["state"].msgs()[-30:] if s.mean_excitation == pytest.approx(1.0)], 5,
               "last command of the burst wins", proc=p)
    v = wait_until(lambda: (lambda d: d[0] if d and int(d[0]["burst_coalesced"]) > 0 else None)(diag_values(c)), 5,
                   "burst counter", proc=p)
    assert int(v["commands_accepted"]) >= 10


def _call(node, client, req, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout), f"service {client.srv_name} not available"
    fut = client.call_async(req)
    t0 = time.monotonic()
    while not fut.done() and time.monotonic() - t0 < timeout:
        time.sleep(0.01)
    assert fut.done(), f"no answer from {client.srv_name} within {timeout} s"
    return fut.result()


def test_parameters_list_get_set(running, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters

    p, c, _ = running
    n = rclpy_node
    base = f"{NS}/soleus"
    lst = n.create_client(ListParameters, f"{base}/list_parameters")
    get = n.create_client(GetParameters, f"{base}/get_parameters")
    set_ = n.create_client(SetParameters, f"{base}/set_parameters")
    try:
        names = _call(n, lst, ListParameters.Request()).result.names
        for k in ["state_rate", "marker_rate", "input_timeout", "frame_id", "use_sim_time", "demo", "shm.enable"]:
            assert k in names, names
        r = _call(n, get, GetParameters.Request(names=["state_rate", "frame_id", "marker_rate"]))
        assert r.values[0].type == ParameterType.PARAMETER_DOUBLE and r.values[0].double_value == 1000.0
        assert r.values[1].string_value == "muscle"
        assert r.values[2].double_value == 5.0

        def param(name, **kw):
            return Parameter(name=name, value=ParameterValue(**kw))

        res = _call(n, set_, SetParameters.Request(parameters=[
            param("fibre_rate", type=ParameterType.PARAMETER_DOUBLE, double_value=20.0),
            param("state_rate", type=ParameterType.PARAMETER_DOUBLE, double_value=-5.0),
            param("shm.enable", type=ParameterType.PARAMETER_BOOL, bool_value=True),
            param("frame_id", type=ParameterType.PARAMETER_INTEGER, integer_value=3),
        ])).results
        assert res[0].successful, res[0].reason
        assert not res[1].successful and "state_rate" in res[1].reason
        assert not res[2].successful
        assert not res[3].successful
        r = _call(n, get, GetParameters.Request(names=["fibre_rate", "state_rate"]))
        assert r.values[0].double_value == 20.0 and r.values[1].double_value == 1000.0
        # The new rate takes effect: ~20 Hz of fibre_states.
        time.sleep(0.5)
        t = time.monotonic()
        time.sleep(2.0)
        got = len(c["fibres"].since(t))
        assert 10 <= got <= 60, f"{got} fibre_states in 2 s at 20 Hz"
    finally:
        for cl in (lst, get, set_):
            n.destroy_client(cl)


def test_reset_service(running, rclpy_node):
    from myolattice.srv import Reset

    p, c, pubs = running
    n = rclpy_node
    for _ in range(5):
        send(pubs, [1.0])
        time.sleep(0.05)
    wait_until(lambda: [s for s in c["state"].msgs()[-10:] if s.mean_activation > 0.5], 5, "activated", proc=p)
    cl = n.create_client(Reset, f"{NS}/soleus/reset")
    try:
        before = len(c["state"].msgs())
        r = _call(n, cl, Reset.Request(clear_excitation=True))
        assert r.success and "reset" in r.message

        # The reset shows on the wire as the step counter starting again. Finding it by
        # step, not by receive time, keeps the test independent of how far this
        # process's executor lags behind the node's 1 kHz stream under load.
        def after_restart():
            ms = c["state"].msgs()
            for i in range(max(before, 1), len(ms)):
                if ms[i].step < ms[i - 1].step:
                    return ms[i:] if len(ms) - i >= 20 else None
            return None

        after = wait_until(after_restart, 5, "states after the step counter restarted", proc=p)
        assert after[0].step < 1000, after[0].step
        assert after[0].mean_activation < 0.5, after[0]
        assert after[-1].mean_excitation == 0.0
    finally:
        n.destroy_client(cl)


def test_raw_subscription_gives_recorder_bytes(running, rclpy_node):
    from myolattice.msg import MuscleState
    from rclpy.serialization import deserialize_message

    p, c, _ = running
    raw = Collector(rclpy_node, MuscleState, f"{NS}/muscle_state", qos()["sensor"], raw=True)
    try:
        msgs = wait_until(lambda: raw.msgs() if len(raw.msgs()) >= 5 else None, 10, "raw messages", proc=p)
        for b in msgs[-5:]:
            assert isinstance(b, bytes)
            assert b[:4] == b"\x00\x01\x00\x00", b[:8]
            m = deserialize_message(b, MuscleState)
            assert m.header.frame_id == "muscle"
            assert math.isfinite(m.tendon_force)
        # rosbags decodes the same bytes with the repo's .msg definitions (an independent CDR reader).
        from rosbags.typesys import Stores, get_typestore, get_types_from_msg

        ts = get_typestore(Stores.ROS2_JAZZY)
        ts.register(get_types_from_msg((ROOT / "msg" / "MuscleState.msg").read_text(), "myolattice/msg/MuscleState"))
        d = ts.deserialize_cdr(msgs[-1], "myolattice/msg/MuscleState")
        m = deserialize_message(msgs[-1], MuscleState)
        assert d.step == m.step and d.tendon_force == m.tendon_force and d.header.frame_id == "muscle"
    finally:
        raw.close()


def test_sim_time_follows_clock(node_proc, rclpy_node):
    from builtin_interfaces.msg import Time
    from myolattice.msg import MuscleState
    from rosgraph_msgs.msg import Clock

    n = rclpy_node
    q = qos()
    p = node_proc(ros_args=["-r", "__ns:=/simt", "-p", "use_sim_time:=true"])
    col = Collector(n, MuscleState, "/simt/muscle_state", q["sensor"])
    clock_pub = n.create_publisher(Clock, "/clock", q["reliable"])
    try:
        base = 1000 * 10**9
        t0 = time.monotonic()
        k = 0
        # Publish /clock at 100 Hz, advancing 10 ms per tick, until states flow for 1 s of sim time.
        while time.monotonic() - t0 < 30:
            ns = base + k * 10_000_000
            clock_pub.publish(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))
            k += 1
            time.sleep(0.01)
            ms = col.msgs()
            if ms and stamp_ns(ms[-1].header) >= base + 10**9:
                break
        ms = col.msgs()
        assert ms, p.log()[-3000:]
        stamps = [stamp_ns(m.header) for m in ms]
        assert min(stamps) >= base - 10**9, "stamps follow /clock, not the wall clock"
        assert max(stamps) <= base + k * 10_000_000 + 10**8
        # Sim time advanced by the clock: steps ~ (clock advance) / dt.
        last = ms[-1]
        assert last.time == pytest.approx((stamps[-1] - stamps[0]) * 1e-9 + ms[0].time, abs=0.05)
        subs = dict(n.get_subscriber_names_and_types_by_node("myolattice", "/simt"))
        assert "rosgraph_msgs/msg/Clock" in subs.get("/clock", []), subs
        # Clock stops -> simulation stops.
        time.sleep(0.5)
        n_before = len(col.msgs())
        time.sleep(0.5)
        assert len(col.msgs()) - n_before <= 5
    finally:
        col.close()
        n.destroy_publisher(clock_pub)


def test_params_file_remap_and_localhost_env(node_proc, rclpy_node, tmp_path):
    from myolattice.msg import ModelInfo, MuscleState

    pf = tmp_path / "p.yaml"
    pf.write_text("/**:\n  ros__parameters:\n    frame_id: soleus_frame\n    state_rate: 200.0\n"
                  "/pf/myolattice:\n  ros__parameters:\n    marker_rate: 0.0\n")
    p = node_proc(ros_args=["-r", "__ns:=/pf", "--params-file", str(pf), "-r", "muscle_state:=/remapped/state",
                            "-p", "state_rate:=250.0"],
                  env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    q = qos()
    col = Collector(rclpy_node, MuscleState, "/remapped/state", q["sensor"])
    info = Collector(rclpy_node, ModelInfo, "/pf/model_info", q["latched"])
    try:
        wait_until(lambda: len(col.msgs()) > 100, 30, "remapped muscle_state", proc=p)
        assert col.msgs()[-1].header.frame_id == "soleus_frame"
        # -p after --params-file wins: 250 Hz (dt 1 ms -> every 4th step).
        st = [stamp_ns(m.header) for m in col.msgs()[-50:]]
        gaps = {b - a for a, b in zip(st, st[1:])}
        assert min(gaps) == 4_000_000, gaps
        i = wait_until(lambda: info.msgs(), 10, "model_info", proc=p)[-1]
        assert i.marker_rate == 0.0 and i.state_rate == 250.0
        assert "localhost only" in p.log()
    finally:
        col.close()
        info.close()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_clean_shutdown_on_signal(node_proc, ros_ws, sig):
    require_netns()
    p = node_proc(ros_args=["-r", "__ns:=/sig"])
    wait_until(lambda: "node /sig/myolattice" in p.log(), 30, "node start", proc=p)
    time.sleep(1.0)
    t = time.monotonic()
    rc = p.stop(sig, timeout=10)
    assert rc == 0, p.log()[-3000:]
    assert time.monotonic() - t < 5
    assert "shutting down /sig/myolattice" in p.log()


def test_demo_contracts_without_other_nodes(node_proc, rclpy_node):
    from myolattice.msg import MuscleState

    p = node_proc(args=["--demo"], ros_args=["-r", "__ns:=/demo", "-p", "demo_period:=2.0"])
    col = Collector(rclpy_node, MuscleState, "/demo/muscle_state", qos()["sensor"])
    try:
        wait_until(lambda: [m for m in col.msgs() if m.mean_excitation > 0.5], 30, "demo excitation", proc=p)
        wait_until(lambda: "exc=" in p.log() and "F=" in p.log(), 5, "one-line status", proc=p)
        # discovery can take seconds: keep collecting until the demo's cycle shows in the force
        def force_spread():
            ms = col.msgs()
            return bool(ms) and max(m.tendon_force for m in ms) > min(m.tendon_force for m in ms) + 1.0

        wait_until(force_spread, 30, "demo force rising and falling", proc=p)
        ms = col.msgs()
        assert max(m.tendon_force for m in ms) > min(m.tendon_force for m in ms) + 1.0
    finally:
        col.close()


def test_installed_executable_runs(ros_ws):
    """`ros2 run myolattice myolattice` resolves lib/myolattice/myolattice under the package prefix."""
    require_netns()
    require_binary()
    from ament_index_python.packages import get_package_prefix

    prefix = get_package_prefix("myolattice")
    exe = os.path.join(prefix, "lib", "myolattice", "myolattice")
    assert os.access(exe, os.X_OK), f"{exe} missing (was target/release/myolattice built before colcon?)"
    env = dict(os.environ, RUST_LOG="info,rustdds=warn")
    r = subprocess.run([exe, "--duration", "1.5", "--ros-args", "-r", "__ns:=/installed", "-p", "shm.enable:=false"],
                       capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "node /installed/myolattice" in r.stderr
    share = os.path.join(prefix, "share", "myolattice")
    assert os.path.exists(os.path.join(share, "package.xml"))


def test_interfaces_match_jazzy_definitions(ros_ws):
    """The hand-written standard types equal the Jazzy wheels' .msg files; all schemas parse with rosbags."""
    require_binary()
    import sys

    out = subprocess.run([str(BIN), "node", "--print-interfaces"], capture_output=True, text=True, timeout=30, check=True)
    defs = json.loads(out.stdout)
    share = os.path.join(sys.prefix, "share")

    def strip(text):
        lines = []
        for ln in text.splitlines():
            ln = ln.split("#", 1)[0].strip()
            if ln:
                lines.append(" ".join(ln.split()))
        return lines

    for name, d in defs.items():
        pkg, _, typ = name.split("/")
        if pkg == "myolattice":
            src = ROOT / "msg" / f"{typ}.msg"
            assert d["definition"] == src.read_text(), name
            continue
        path = os.path.join(share, pkg, "msg", f"{typ}.msg")
        with open(path) as f:
            assert strip(d["definition"]) == strip(f.read()), name
        assert d["dds_type_name"] == f"{pkg}::msg::dds_::{typ}_"
    from rosbags.typesys import get_types_from_msg

    for name, d in defs.items():
        sections = d["schema"].split("=" * 80 + "\n")
        types = {}
        for k, sec in enumerate(sections):
            if k == 0:
                types.update(get_types_from_msg(sec, name))
            else:
                head, body = sec.split("\n", 1)
                assert head.startswith("MSG: ")
                types.update(get_types_from_msg(body, head[5:].strip()))
        assert name in types
