"""Hostile peers and inputs (issue 14): one regression test per row of the issue's table.

Every test runs `myolattice node` inside the isolated namespace (scripts/netns-run) against
an rclpy peer on Fast DDS, with bounded waits. Each test prints one ``FIGURES {...}`` line
(rates, RSS, exit codes) so the same scenario can be measured on an older binary
(``MYOLATTICE_BIN=... pytest -s``).
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import signal
import time
from pathlib import Path

import sys

import pytest

from conftest import wait_until
from test_ros_node import Collector, _call, qos, stamp_ns

NS = "/hostile"
NODE = "soleus"
FQN = f"{NS}/{NODE}"
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))


def figures(**kw):
    print("FIGURES " + json.dumps(kw, sort_keys=True))


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


def diag(col, name_part=NODE):
    for d in reversed(col.msgs()):
        for st in d.status:
            if name_part in st.name:
                return {kv.key: kv.value for kv in st.values}, st
    return None


def rate(col, seconds: float) -> float:
    """The node's step rate over the next `seconds` (Hz), from the `step` counter of the
    MuscleState messages received: a subscriber starved of CPU drops best-effort messages,
    and counting them would measure the subscriber instead of the node."""
    t = time.monotonic()
    time.sleep(seconds)
    with col.lock:
        got = [(tt, m) for tt, m in col.items if tt >= t]
    if len(got) < 2:
        return len(got) / seconds
    (t_a, a), (t_b, b) = got[0], got[-1]
    return (b.step - a.step) / (t_b - t_a) if t_b > t_a else len(got) / seconds


class Params:
    """get/set through the node's parameter services."""

    def __init__(self, node, fqn):
        from rcl_interfaces.srv import GetParameters, SetParameters

        self.n = node
        self.get_c = node.create_client(GetParameters, f"{fqn}/get_parameters")
        self.set_c = node.create_client(SetParameters, f"{fqn}/set_parameters")

    def set(self, name, value, no_reply_within=None):
        """The SetResult; with `no_reply_within` (s), None if no reply comes within it."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        if isinstance(value, bool):
            v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
        elif isinstance(value, int):
            v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        elif isinstance(value, float):
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        else:
            v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        req = SetParameters.Request(parameters=[Parameter(name=name, value=v)])
        if no_reply_within is not None:
            assert self.set_c.wait_for_service(timeout_sec=15)
            fut = self.set_c.call_async(req)
            t0 = time.monotonic()
            while not fut.done() and time.monotonic() - t0 < no_reply_within:
                time.sleep(0.01)
            return fut.result().results[0] if fut.done() else None
        r = _call(self.n, self.set_c, req, timeout=15)
        return r.results[0]

    def get(self, name):
        from rcl_interfaces.srv import GetParameters

        return _call(self.n, self.get_c, GetParameters.Request(names=[name]), timeout=15).values[0]

    def close(self):
        self.n.destroy_client(self.get_c)
        self.n.destroy_client(self.set_c)


# Every node here runs its threads under SCHED_FIFO (`realtime_priority`, as a 1 kHz control
# loop is deployed): the rates and lags then measure the node's handling of the hostile input,
# not whatever else shares the two cores (builds made 50-100 ms quiet lags without it).
RT_PRIORITY = 20


def start(node_proc, extra=(), args=(), name=NODE, ns=NS, shm=False):
    return node_proc(
        args=["--config", str(ROOT / "config" / "soleus_ankle.yaml"), *args],
        ros_args=["-r", f"__ns:={ns}", "-r", f"__node:={name}", "-p", "diagnostics_rate:=5.0",
                  "-p", f"realtime_priority:={RT_PRIORITY}", *extra],
        shm=shm,
        name=name,
    )


@pytest.fixture
def hostile(node_proc, rclpy_node):
    """A node with an ankle joint, the peer's muscle_state and /diagnostics collectors and
    publishers of every kinematic and activation input."""
    from diagnostic_msgs.msg import DiagnosticArray
    from myolattice.msg import MuscleState
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    q = qos()
    p = start(node_proc)
    n = rclpy_node
    state = Collector(n, MuscleState, f"{NS}/muscle_state", q["sensor"])
    dg = Collector(n, DiagnosticArray, "/diagnostics", q["reliable"])
    pubs = {
        "js": n.create_publisher(JointState, f"{NS}/joint_states", q["reliable"]),
        "len": n.create_publisher(Float64MultiArray, f"{NS}/muscle_tendon_length", q["reliable"]),
        "arr": n.create_publisher(Float64MultiArray, f"{NS}/activation_array", q["reliable"]),
    }
    params = Params(n, FQN)
    wait_until(lambda: len(state.msgs()) > 50, 30, "muscle_state", proc=p)
    wait_until(lambda: diag(dg), 20, "diagnostics", proc=p)
    wait_until(lambda: all(pb.get_subscription_count() > 0 for pb in pubs.values()), 20, "inputs matched", proc=p)
    yield p, state, dg, pubs, params
    params.close()
    state.close()
    dg.close()
    for pb in pubs.values():
        n.destroy_publisher(pb)


def joint_state(pubs, pos, vel):
    from sensor_msgs.msg import JointState

    m = JointState()
    m.name = ["ankle_angle_r"]
    m.position = [float(pos)]
    m.velocity = [float(vel)]
    pubs["js"].publish(m)


def length_msg(pubs, data):
    from std_msgs.msg import Float64MultiArray

    pubs["len"].publish(Float64MultiArray(data=[float(x) for x in data]))


def test_use_sim_time_both_ways_keeps_steps_and_stamps(hostile, rclpy_node):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    p, state, dg, pubs, params = hostile
    n = rclpy_node
    clock = n.create_publisher(Clock, "/clock", qos()["reliable"])
    try:
        r0 = rate(state, 1.0)
        steps0 = int(diag(dg)[0]["steps"])
        # first without any /clock: stepping pauses, then resumes on false
        assert params.set("use_sim_time", True).successful
        time.sleep(0.5)
        assert params.set("use_sim_time", False).successful
        wait_until(lambda: params.get("use_sim_time").bool_value is False, 5, "use_sim_time false (no clock)")
        time.sleep(0.5)
        r_noclock = rate(state, 1.0)
        figures(row="use_sim_time_no_clock", rate_after_hz=r_noclock)
        assert r_noclock > 0.3 * r0, f"{r_noclock} Hz after true/false without a clock"
        assert params.set("use_sim_time", True).successful
        base = 5000 * 10**9
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < 2.0:
            ns = base + k * 10_000_000
            clock.publish(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))
            k += 1
            time.sleep(0.01)
        sim = [stamp_ns(m.header) for m in state.since(t0 + 1.0)]
        res = params.set("use_sim_time", False)
        assert res.successful, res.reason
        wait_until(lambda: params.get("use_sim_time").bool_value is False, 5, "use_sim_time false")
        time.sleep(0.5)
        r1 = rate(state, 1.0)
        after = state.msgs()[-20:]
        wall = time.time()
        steps1 = int(diag(dg)[0]["steps"])
        figures(row="use_sim_time", rate_before_hz=r0, rate_after_hz=r1, sim_stamps=len(sim),
                steps_before=steps0, steps_after=steps1, alive=p.alive())
        assert sim and all(base - 10**9 <= s <= base + k * 10_000_000 + 10**8 for s in sim), \
            "stamps followed /clock while use_sim_time was true"
        assert r1 > 0.3 * r0, f"stepping after use_sim_time false: {r1} Hz (before {r0} Hz)"
        assert steps1 > steps0, "the step count goes on, never reset"
        ages = [wall - stamp_ns(m.header) * 1e-9 for m in after]
        assert all(-0.5 < a < 1.0 for a in ages), f"wall-clock stamps after the switch back: ages {ages[:3]} s"
        st = [stamp_ns(m.header) for m in after]
        assert st == sorted(st)
    finally:
        n.destroy_publisher(clock)


def test_startup_only_parameters_refuse_with_a_reason(hostile):
    p, state, dg, pubs, params = hostile
    for name, value in [("shm.enable", False), ("shm.enable", True), ("model", "x.yaml"), ("shm.max_subscribers", 4)]:
        res = params.set(name, value)
        figures(row="startup_only", name=name, successful=res.successful, reason=res.reason[:120])
        assert not res.successful, f"{name}: run-time change reported successful"
        assert "start-up" in res.reason and name in res.reason, res.reason
    assert params.get("shm.enable").bool_value is False


def test_integer_accepted_for_double_parameters(hostile):
    from rcl_interfaces.msg import ParameterType

    p, state, dg, pubs, params = hostile
    res = params.set("fibre_rate", 20)
    figures(row="integer_for_double", successful=res.successful, reason=res.reason)
    assert res.successful, res.reason
    v = wait_until(lambda: (lambda v: v if v.type == ParameterType.PARAMETER_DOUBLE else None)(params.get("fibre_rate")),
                   5, "fibre_rate stored as a double")
    assert v.double_value == 20.0
    assert not params.set("frame_id", 3).successful


OUT_OF_RANGE = [
    ("state_rate", 1e12), ("diagnostics_rate", 1e12), ("warn_interval", 0.0), ("demo_period", 1e-300),
    ("input_timeout", 1e308), ("kinematics_timeout", 1e300), ("kinematics_max_extrapolation", 1e300),
    ("marker_samples", 100000), ("marker_max_fibres", 10**9), ("max_catchup_steps", 10**9),
    ("frame_id", "f" * 4096), ("frame_id", ""),
]
# The node's DDS sample cap for service requests (src/ros/node.rs
# NODE_MAX_OTHER_SAMPLE_BYTES): a larger request is dropped by the patched RustDDS before it
# is reassembled, so it gets no reply at all.
NODE_MAX_OTHER_SAMPLE_BYTES = 64 << 10


def test_out_of_range_parameters_refused(hostile):
    p, state, dg, pubs, params = hostile
    time.sleep(1.0)
    rss0 = rss_kb(p.pid)
    bad = []
    for name, value in OUT_OF_RANGE:
        log0 = len(p.log())
        res = params.set(name, value)
        time.sleep(0.2)
        grown = len(p.log()) - log0
        r = rate(state, 0.3)
        figures(row="range", name=name, value=str(value)[:20], successful=res.successful,
                reason_len=len(res.reason), log_bytes=grown, rate_hz=r, rss_kb=rss_kb(p.pid))
        if res.successful or len(res.reason) > 400 or grown > 20_000 or r < 500:
            bad.append((name, str(value)[:20], res.successful, len(res.reason), grown, r))
    # 1 MB and 10 MB values (the rows: 300 Hz / 50 Hz, RSS 0.5 / 4.5 GB, the whole
    # value logged): three 1 MB and seven 10 MB requests, each over the node's cap for
    # service requests, dropped before reassembly: no reply, no memory, and the node answers
    # the next request.
    rss_one = rss_kb(p.pid)
    t0 = time.monotonic()
    replies = [params.set("frame_id", c * n, no_reply_within=2.0)
               for c, n in [("a", 10**6), ("b", 10**6), ("c", 10**6)] + [(c, 10**7) for c in "ghijklm"]]
    assert 10**6 > NODE_MAX_OTHER_SAMPLE_BYTES
    log1 = p.log()
    time.sleep(1.0)
    rss_flood = rss_kb(p.pid)
    after = params.set("frame_id", "x" * 300)
    figures(row="range_1MB_10MB", replies=[r is not None for r in replies], rss0_kb=rss0, rss_before_kb=rss_one,
            rss_after_kb=rss_flood, seconds=time.monotonic() - t0,
            dropped_lines=log1.count("dropping a fragmented sample"), next_reply=after.reason[:60])
    assert all(r is None for r in replies), "a 1 MB or 10 MB request was reassembled and answered"
    assert "dropping a fragmented sample" in log1
    assert not after.successful and "frame_id" in after.reason
    assert not bad, f"accepted, or long replies/logs, or slowed: {bad}"
    # memory within 10 % of where it was before the out-of-range values and after the flood
    # (before: +6 MB left by one reassembled 1 MB value)
    assert rss_one <= rss0 * 1.10, f"RSS {rss0} -> {rss_one} kB after the out-of-range values"
    assert rss_flood <= rss0 * 1.10, f"RSS {rss0} -> {rss_flood} kB after ten 1-10 MB values"


def test_largest_allowed_frame_id_and_markers_keep_the_rate(hostile):
    p, state, dg, pubs, params = hostile
    rss0 = rss_kb(p.pid)
    for name, value in [("frame_id", "f" * 256), ("marker_samples", 64), ("marker_max_fibres", 512), ("marker_rate", 100.0)]:
        res = params.set(name, value)
        assert res.successful, (name, res.reason)
    time.sleep(1.0)
    r = rate(state, 2.0)
    rss1 = rss_kb(p.pid)
    d = diag(dg)[0]
    figures(row="frame_id_markers_max", rate_hz=r, rss0_kb=rss0, rss1_kb=rss1, max_lag_ms=d["max_lag_ms"],
            skipped=d["skipped_steps"])
    assert r > 500, f"{r} Hz of muscle_state at the largest allowed frame_id and marker sizes"
    assert rss1 < rss0 * 1.5 + 20_000
    assert state.msgs()[-1].header.frame_id == "f" * 256


IMPLAUSIBLE = [
    ("position -10 rad", lambda pubs: joint_state(pubs, -10.0, 0.0)),
    ("velocity -1000 rad/s", lambda pubs: joint_state(pubs, 0.0, -1000.0)),
    ("position 1e300", lambda pubs: joint_state(pubs, 1e300, 0.0)),
    ("length [0.5] m", lambda pubs: length_msg(pubs, [0.5])),
    ("length [1e6] (mm)", lambda pubs: length_msg(pubs, [1e6])),
]


def test_implausible_kinematics_rejected_node_keeps_running(hostile):
    p, state, dg, pubs, params = hostile
    for what, send in IMPLAUSIBLE:
        d0 = diag(dg)[0]
        t0 = time.monotonic()
        for _ in range(5):
            send(pubs)
            time.sleep(0.05)
        time.sleep(1.0)
        alive = p.alive()
        r = rate(state, 0.5) if alive else 0.0
        figures(row="kinematics", what=what, alive=alive, exit=p.proc.returncode, rate_hz=r,
                seconds=time.monotonic() - t0)
        assert alive and r > 500, (what, p.log()[-2000:])
        d = wait_until(lambda: (lambda x: x if x and x[0].get("kinematics_out_of_range", "0") != d0.get("kinematics_out_of_range", "0") else None)(diag(dg)),
                       5, f"{what}: out-of-range kinematics counted", proc=p)[0]
        assert int(d["step_errors"]) == int(d0["step_errors"]), f"{what} reached the mechanics"


def test_large_plausible_jumps_and_longest_extrapolation(hostile):
    """A ±1 rad jump (5 cm of length) is slewed, not stepped; the longest allowed
    extrapolation with a velocity keeps the length in range (the issue's 1e300 case)."""
    p, state, dg, pubs, params = hostile
    assert params.set("kinematics_timeout", 3600.0).successful
    assert params.set("kinematics_max_extrapolation", 0.5).successful
    for pos in (-1.0, 1.0, -1.0, 0.0):
        joint_state(pubs, pos, 0.0)
        time.sleep(0.3)
    joint_state(pubs, 0.0, -0.5)
    time.sleep(3.0)
    alive = p.alive()
    r = rate(state, 1.0) if alive else 0.0
    d = diag(dg)[0]
    figures(row="extrapolation", alive=alive, exit=p.proc.returncode, rate_hz=r, step_errors=d["step_errors"],
            input_faults=d.get("input_faults"), length=d["muscle_tendon_length_m"])
    assert alive and r > 500
    assert int(d["consecutive_faults"]) == 0


def steal_ms() -> float:
    """CPU time the hypervisor took from this VM's vCPUs, summed over them (/proc/stat
    `steal`): it stalls every thread of the guest, real-time or not, and is nobody's in it."""
    with open("/proc/stat") as f:
        fields = f.readline().split()
    assert fields[0] == "cpu", fields
    return int(fields[8]) * 1000.0 / os.sysconf("SC_CLK_TCK")


def lag_periods(log: str) -> list[float]:
    """The node's per-second `lag(max)=… ms` figures (its status lines), oldest first."""
    return [float(x.split("lag(max)=")[1].split("ms")[0]) for x in log.splitlines() if "lag(max)=" in x]


def error_lines(log: str) -> int:
    """Lines logged at ERROR level (env_logger: `[stamp ERROR target] …`)."""
    return sum(1 for ln in log.splitlines() if " ERROR " in ln)


# The cap on a fragmented sample's claimed size (vendor/rustdds, `// myolattice patch:`).
MAX_SAMPLE_BYTES = 16 << 20


def test_activation_array_flood_is_bounded(hostile, rclpy_node):
    """Twelve 10^7-element activation arrays (80 MB each, fragmented): refused by the
    patched RustDDS before any buffer is allocated, so no step stalls by more than 5 ms,
    memory returns to within 10 % of its baseline, and the log gets a bounded number of
    lines (before the patch: lag 268 ms, 2096-3387 steps skipped, RSS 23 MB -> 1.5 GB that
    stayed, 20 441 ERROR lines)."""
    from std_msgs.msg import Float64MultiArray

    p, state, dg, pubs, params = hostile
    assert diag(dg)[0]["realtime"] == f"SCHED_FIFO {RT_PRIORITY}", diag(dg)[0]["realtime"]
    time.sleep(1.0)
    # a quiet window as long as the flood, for the machine's own lag (other processes on
    # the cores); the flood may add at most 5 ms to it
    q0 = time.monotonic()
    log_q = p.log()
    dq = diag(dg)[0]
    time.sleep(5.0)
    rss0 = rss_kb(p.pid)
    d0 = diag(dg)[0]
    log0 = p.log()
    quiet_rate = len(state.since(q0)) / (time.monotonic() - q0)
    quiet = lag_periods(log0)[len(lag_periods(log_q)):]
    quiet_diag = [float(kv.value) for m in dg.since(q0) for st in m.status if NODE in st.name
                  for kv in st.values if kv.key == "max_lag_ms"]
    skipped_quiet = int(d0["skipped_steps"]) - int(dq["skipped_steps"])
    lags_before = lag_periods(log0)
    big = Float64MultiArray()
    big.data = [0.5] * 10**7
    assert 8 * len(big.data) > MAX_SAMPLE_BYTES
    t0 = time.monotonic()
    steal0 = steal_ms()
    peak = rss0
    for _ in range(12):
        pubs["arr"].publish(big)
        peak = max(peak, rss_kb(p.pid))
    flood_s = time.monotonic() - t0
    # the peer's writer keeps its samples until acknowledged: the node acknowledges the
    # refused ones as not available, so the flood ends (bounded wait on the peer's side)
    time.sleep(max(0.0, 5.0 - flood_s))
    peak = max(peak, rss_kb(p.pid))
    flood_window = time.monotonic() - t0
    stolen = steal_ms() - steal0
    d_end = diag(dg)[0]
    t1 = time.monotonic()
    while rss_kb(p.pid) > rss0 * 1.10 and time.monotonic() - t1 < 15:
        time.sleep(0.5)
    settle = time.monotonic() - t1
    rss1 = rss_kb(p.pid)
    r = rate(state, 1.0)
    d = diag(dg)[0]
    log = p.log()
    during = lag_periods(log)[len(lags_before):]
    with dg.lock:  # the flood window
        window = [m for tt, m in dg.items if t0 <= tt <= t0 + flood_window]
    diag_lags = [float(kv.value) for m in window for st in m.status if NODE in st.name
                 for kv in st.values if kv.key == "max_lag_ms"]
    skipped = int(d_end["skipped_steps"]) - int(d0["skipped_steps"])
    quiet_s = 5.0
    new_log = log[len(log0):]
    dropped_lines = new_log.count("dropping a fragmented sample")
    quiet_max = max(quiet + quiet_diag, default=0.0)
    flood_max = max(during[:max(1, round(flood_window))] + diag_lags, default=None)
    figures(row="flood", rss0_kb=rss0, peak_kb=peak, rss_after_kb=rss1, settle_s=settle, rate_after_hz=r,
            max_lag_ms=flood_max, lag_periods_ms=during[:20], quiet_max_lag_ms=quiet_max,
            quiet_lag_periods_ms=quiet, skipped=skipped, skipped_quiet=skipped_quiet, quiet_rate_hz=quiet_rate, flood_window_s=flood_window,
            steal_ms=stolen,
            undecodable=int(d["rejected_undecodable"]) - int(d0["rejected_undecodable"]), flood_s=flood_s,
            alive=p.alive(), step_errors=d["step_errors"], error_lines=error_lines(new_log),
            dropped_lines=dropped_lines, log_bytes=len(new_log))
    assert p.alive() and int(d["step_errors"]) == int(d0["step_errors"])
    assert during and diag_lags and quiet, "no lag figures"
    # no step later than 5 ms (before the patch: 147-268 ms next to a quiet 0.5 ms, 2 000-3 400
    # steps skipped, from the node's own work). Time the hypervisor took from the VM during
    # the flood is added: a host that throttles a busy VM stops it for 100 ms at a time
    # (seen on the development VM while builds ran), which no guest thread can prevent.
    assert flood_max <= 5.0 + stolen, \
        f"a step stalled by more than 5 ms: {during} / {diag_lags}, quiet {quiet}, {stolen} ms stolen by the host"
    # dt is 1 ms: each stolen ms can cost one step
    assert skipped <= stolen / 1.0, \
        f"{skipped} steps skipped during the flood ({skipped_quiet} in the {quiet_s} s quiet window), {stolen} ms stolen by the host"
    assert rss1 <= rss0 * 1.10, f"RSS {rss1} kB after the flood, baseline {rss0} kB"
    # while it lasts: nothing is reassembled (the node's cap is 1 MiB), so what the peak adds
    # is RustDDS's receive buffers and the allocator's: bounded here by 64 MiB (before: 1 GB)
    assert peak <= rss0 * 1.10 + 4 * MAX_SAMPLE_BYTES // 1024, f"RSS peaked at {peak} kB (baseline {rss0} kB)"
    # refused before decoding: the node's own decoder never saw them
    assert int(d["rejected_undecodable"]) == int(d0["rejected_undecodable"])
    # one rate-limited line per 5 s, not one per datagram
    assert 1 <= dropped_lines <= 2 + (time.monotonic() - t0) / 5, dropped_lines
    assert error_lines(new_log) < 10, new_log[-3000:]
    assert r > 0.5 * quiet_rate, f"{r} Hz after the flood, {quiet_rate} Hz before"


def rtps_datafrag(sample_size: int, sn: int = 1, frag_size: int = 1024) -> bytes:
    """One RTPS message (a header and a DATA_FRAG submessage, RTPS 2.3 sec. 9.4.5.3) for the
    SPDP participant reader, with fragment 1 of a sample claiming `sample_size` bytes."""
    import struct

    prefix = os.urandom(12)
    header = b"RTPS" + bytes([2, 3, 0x01, 0x0F]) + prefix
    spdp_reader, spdp_writer = bytes([0, 1, 0, 0xC7]), bytes([0, 1, 0, 0xC2])
    payload = bytes([0, 3, 0, 0]) + bytes(frag_size - 4)  # PL_CDR_LE, then zeros
    body = (struct.pack("<HH", 0, 28) + spdp_reader + spdp_writer + struct.pack("<iI", 0, sn)
            + struct.pack("<IHHI", 1, 1, frag_size, sample_size) + payload)
    return header + struct.pack("<BBH", 0x16, 0x01, len(body)) + body


def test_forged_datafrag_claiming_gigabytes_is_refused(hostile):
    """One 1 kB datagram claiming a 4 GB sample: RustDDS 0.15.1 allocated and zeroed the
    whole claimed size on the first fragment (a single-packet memory DoS); the patched copy
    refuses anything over the cap before allocating."""
    import socket

    from conftest import DOMAIN_ID

    p, state, dg, pubs, params = hostile
    rss0 = rss_kb(p.pid)
    log0 = len(p.log())
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        port = 7400 + 250 * DOMAIN_ID  # SPDP multicast port (RTPS 2.3 sec. 9.6.1.1)
        for sn, size in enumerate([0xFFFF_FFF0, 2**31, 4 * MAX_SAMPLE_BYTES], start=1):
            sock.sendto(rtps_datafrag(size, sn), ("239.255.0.1", port))
            time.sleep(0.2)
    finally:
        sock.close()
    time.sleep(1.0)
    rss1 = rss_kb(p.pid)
    r = rate(state, 0.5)
    refused = "dropping a fragmented sample" in p.log()[log0:]
    figures(row="forged_datafrag", rss0_kb=rss0, rss_after_kb=rss1, alive=p.alive(), rate_hz=r, refused=refused)
    assert p.alive() and r > 500
    assert rss1 <= rss0 * 1.10, f"RSS {rss0} -> {rss1} kB after a forged 4 GB DATA_FRAG"
    wait_until(lambda: "dropping a fragmented sample" in p.log()[log0:], 10, "the oversize sample refused", proc=p)


def test_forged_writer_guids_leave_nothing_behind(hostile):
    """20 000 datagrams, each from a new forged GUID prefix with fragment 1 of a sample under
    the cap: RustDDS kept a fragment assembler and a route observation per writer or prefix
    for good (+14 MB after 5 000, +17 MB after 20 000, about 0.85-3 kB apiece); the patched
    copy keeps at most 64 assemblers and 1 024 observed prefixes per participant."""
    import socket

    from conftest import DOMAIN_ID

    p, state, dg, pubs, params = hostile
    time.sleep(1.0)
    rss0 = rss_kb(p.pid)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    samples = []
    try:
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        port = 7400 + 250 * DOMAIN_ID  # SPDP multicast port (RTPS 2.3 sec. 9.6.1.1)
        for n in range(1, 20_001):
            sock.sendto(rtps_datafrag(60_000, 1), ("239.255.0.1", port))  # under the 64 KiB cap
            if n % 5_000 == 0:
                time.sleep(0.3)
                samples.append(rss_kb(p.pid))
    finally:
        sock.close()
    time.sleep(3.0)  # the malloc trimmer runs every 2 s
    rss1 = rss_kb(p.pid)
    r = rate(state, 0.5)
    figures(row="forged_writer_guids", rss0_kb=rss0, rss_during_kb=samples, rss_after_kb=rss1, rate_hz=r)
    assert p.alive() and r > 500
    assert rss1 <= rss0 * 1.10, f"RSS {rss0} -> {samples} -> {rss1} kB after 20 000 forged writer GUIDs"


def test_name_collision_warned_and_refused(node_proc, rclpy_node):
    from diagnostic_msgs.msg import DiagnosticArray

    dg = Collector(rclpy_node, DiagnosticArray, "/diagnostics", qos()["reliable"])
    try:
        a = start(node_proc, name="twin", ns="/coll")
        time.sleep(1.0)
        b = start(node_proc, name="twin", ns="/coll")
        wait_until(lambda: "another node named /coll/twin" in b.log() or "another node named /coll/twin" in a.log(),
                   15, "a name-collision warning", proc=b)
        wait_until(lambda: any(kv.key == "name_collision" and kv.value
                               for d in dg.msgs() for st in d.status if "twin" in st.name for kv in st.values),
                   10, "name_collision in /diagnostics")
        c = start(node_proc, name="twin", ns="/coll", extra=["-p", "name_collision:=refuse"])
        t0 = time.monotonic()
        while c.alive() and time.monotonic() - t0 < 15:
            time.sleep(0.1)
        figures(row="name_collision", refused_exit=c.proc.returncode, seconds=time.monotonic() - t0,
                others_alive=[a.alive(), b.alive()])
        assert not c.alive() and c.proc.returncode != 0
        assert "refusing to start" in c.log()
        assert a.alive() and b.alive()
    finally:
        dg.close()


def test_parameters_read_only(node_proc, rclpy_node):
    p = start(node_proc, name="ro", extra=["-p", "parameters_read_only:=true"])
    params = Params(rclpy_node, f"{NS}/ro")
    try:
        res = params.set("state_rate", 100.0)
        assert not res.successful and "read-only" in res.reason, res.reason
        assert params.get("state_rate").double_value == 1000.0
        params.set("use_sim_time", True)
        v = wait_until(lambda: params.get("use_sim_time").bool_value is False or None, 5,
                       "use_sim_time set back to its start-up value", proc=p)
        figures(row="read_only", refused=not res.successful, use_sim_time_after=False if v else True)
        assert p.alive()
    finally:
        params.close()


def test_shm_service_squatted_before_start_is_refused(tmp_path):
    import shutil

    import iceoryx2 as iox2

    import myolattice_shm as m
    from conftest import BIN, DOMAIN_ID, NodeProcess

    prefix = f"myosq{os.getpid()}_"
    root = Path(f"/tmp/myosq{os.getpid()}")
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir()
    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(prefix)
    cfg.global_cfg.root_path = iox2.Path.new(str(root) + "/")
    node = (iox2.NodeBuilder.new().name(iox2.NodeName.new("squatter")).config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc))
    name = f"{NS}/sq/shm_state"
    p = None
    svc = (node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(iox2.Slice[m.ShmWord])
           .user_header(m.ShmFrameHeader).max_publishers(4).max_subscribers(8).create())
    pub = svc.publisher_builder().initial_max_slice_len(16).create()
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), RUST_LOG="info,rustdds=warn,ros2_client=warn")
        p = NodeProcess([str(BIN), "node", "--ros-args", "-r", f"__ns:={NS}", "-r", "__node:=sq",
                         "-p", f"shm.prefix:={prefix}", "-p", f"shm.root_path:={root}"],
                        tmp_path / "sq.log", env)
        t0 = time.monotonic()
        while p.alive() and time.monotonic() - t0 < 20:
            time.sleep(0.1)
        figures(row="shm_squat", exit=p.proc.returncode, seconds=time.monotonic() - t0)
        assert not p.alive() and p.proc.returncode != 0
        assert "squatting" in p.log(), p.log()[-2000:]
        # a consumer refuses the squatted service too
        with pytest.raises(m.SquattedService):
            m.ShmConsumer(name, prefix=prefix, root_path=str(root))
    finally:
        if p is not None and p.alive():
            p.stop()
        pub.delete()
        svc = None
        node = None
        shutil.rmtree(root, ignore_errors=True)
        for f in Path("/dev/shm").glob(f"{prefix}*"):
            f.unlink(missing_ok=True)


def test_shm_consumer_rejects_non_finite_and_foreign_shapes():
    import numpy as np

    import myolattice_shm as m

    h = m.ShmFrameHeader()
    h.time = 0.1
    layout = m.Layout((2, 2, 2), (1, 1, 1), 1, 0)
    frame = m.Frame(h, layout, np.zeros((8, 3)), np.zeros(1, dtype=m.FIBRE_DTYPE))
    m.check_frame(frame)

    class Info:
        sizes, degrees, fibre_group = (2, 2, 2), (1, 1, 1), [0]

    m.check_frame(frame, Info())
    Info.sizes = (3, 2, 2)
    with pytest.raises(m.FrameRejected):
        m.check_frame(frame, Info())
    frame.control_points[3, 1] = float("nan")
    with pytest.raises(m.FrameRejected):
        m.check_frame(frame)
    frame.control_points[3, 1] = 0.0
    h.force[0] = math.inf
    with pytest.raises(m.FrameRejected):
        m.check_frame(frame)


class ShmJointState(ctypes.Structure):
    """`myolattice::ShmJointState_v1` (src/shm/joint_input.rs): 800 bytes, little endian."""

    _fields_ = [
        ("magic", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_int64),
        ("count", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("names", (ctypes.c_char * 32) * 16),
        ("position", ctypes.c_double * 16),
        ("velocity", ctypes.c_double * 16),
    ]

    @staticmethod
    def type_name() -> str:
        return "myolattice::ShmJointState_v1"


def test_shm_joint_frame_with_position_minus_1000_is_rejected(tmp_path, rclpy_node):
    """The table's shared-memory row: a joint-state producer on `<ns>/<node>/shm_joint_state`
    sends position -1000 rad (before: exit 1 within 1 s, "20 failed steps within 1 s"). The
    node rejects and counts it, keeps running and follows the next good frame."""
    import shutil
    import subprocess

    import iceoryx2 as iox2
    from diagnostic_msgs.msg import DiagnosticArray
    from myolattice.msg import MuscleState

    from conftest import BIN, DOMAIN_ID, NodeProcess

    assert ctypes.sizeof(ShmJointState) == 800
    tag = f"myosj{os.getpid()}_"
    root = Path(f"/tmp/{tag}iox2")
    shutil.rmtree(root, ignore_errors=True)
    q = qos()
    state = Collector(rclpy_node, MuscleState, "/shmj/muscle_state", q["sensor"])
    dg = Collector(rclpy_node, DiagnosticArray, "/diagnostics", q["reliable"])
    p = pub = svc = node = None
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID),
                   RUST_LOG="info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn")
        p = NodeProcess([str(BIN), "node", "--config", str(ROOT / "config" / "soleus_ankle.yaml"),
                         "--ros-args", "-r", "__ns:=/shmj", "-r", "__node:=soleus", "-p", "diagnostics_rate:=5.0",
                         "-p", f"shm.prefix:={tag}", "-p", f"shm.root_path:={root}"], tmp_path / "shmj.log", env)
        wait_until(lambda: len(state.msgs()) > 50, 30, "muscle_state", proc=p)
        wait_until(lambda: "kinematic input on iceoryx2 service" in p.log(), 10, "the node's shm joint input", proc=p)
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(tag)
        cfg.global_cfg.root_path = iox2.Path.new(str(root) + "/")
        node = (iox2.NodeBuilder.new().name(iox2.NodeName.new("hostile_joints")).config(cfg)
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc))
        svc = (node.service_builder(iox2.ServiceName.new("/shmj/soleus/shm_joint_state"))
               .publish_subscribe(ShmJointState).open())
        pub = svc.publisher_builder().create()
        seq = [0]

        def send(pos, vel=0.0):
            js = ShmJointState()
            js.magic = int.from_bytes(b"JOINT_V1", "little")
            seq[0] += 1
            js.sequence = seq[0]
            js.stamp_ns = time.time_ns()
            js.count = 1
            js.names[0].value = b"ankle_angle_r"
            js.position[0] = pos
            js.velocity[0] = vel
            pub.send_copy(js)

        send(0.0)
        wait_until(lambda: (lambda d: d and int(d[0].get("kinematics_accepted", "0")) > 0)(diag(dg, "shmj")),
                   10, "the good frame accepted", proc=p)
        d0 = diag(dg, "shmj")[0]
        t0 = time.monotonic()
        for _ in range(5):
            send(-1000.0)
            time.sleep(0.05)
        time.sleep(1.5)
        alive = p.alive()
        r = rate(state, 0.5) if alive else 0.0
        d = wait_until(lambda: (lambda x: x if x and int(x[0].get("kinematics_out_of_range", "0"))
                                > int(d0.get("kinematics_out_of_range", "0")) else None)(diag(dg, "shmj")),
                       5, "the -1000 rad frames counted", proc=p)[0]
        send(0.1)
        acc = wait_until(lambda: (lambda x: x and int(x[0]["kinematics_accepted"]) > int(d["kinematics_accepted"])
                                  and x[0])(diag(dg, "shmj")), 5, "a good frame after the bad ones", proc=p)
        figures(row="shm_joint_-1000", alive=alive, exit=p.proc.returncode, rate_hz=r,
                seconds=time.monotonic() - t0, out_of_range=d["kinematics_out_of_range"],
                step_errors=d["step_errors"], accepted_after=acc["kinematics_accepted"])
        assert alive and r > 500, p.log()[-2000:]
        assert int(d["step_errors"]) == int(d0["step_errors"]), "the -1000 rad angle reached the mechanics"
        assert int(d["kinematics_out_of_range"]) - int(d0["kinematics_out_of_range"]) >= 1
        assert "angle of joint 'ankle_angle_r'" in p.log()
    finally:
        pub = None
        svc = None
        node = None
        if p is not None:
            code = p.stop()
            figures(row="shm_joint_stop", exit=code)
        state.close()
        dg.close()
        subprocess.run(["rm", "-rf", str(root)], check=True, timeout=30)
        left = [f for f in os.listdir("/dev/shm") if f.startswith(tag)]
        for f in left:
            Path("/dev/shm", f).unlink(missing_ok=True)
    assert not [f for f in os.listdir("/dev/shm") if f.startswith(tag)]


def test_input_fault_drops_the_input_and_keeps_the_last_good_state(node_proc, rclpy_node, tmp_path):
    """Point 2: a length inside the plausible range (0.6 × rest) that the lattice cannot follow
    in one step (prescribed insertion, no slew limit to speak of: the lattice inverts). The
    failed step is blamed on the input: the input is dropped, the muscle goes back to its last
    good state, the node runs on and never reaches `max_consecutive_faults`."""
    from diagnostic_msgs.msg import DiagnosticArray
    from myolattice.msg import MuscleState
    from std_msgs.msg import Float64MultiArray

    cfg = tmp_path / "prescribed.yaml"
    cfg.write_text("insertion:\n  mode: prescribed\n")
    q = qos()
    ns = "/infault"
    p = node_proc(args=["--config", str(cfg)],
                  ros_args=["-r", f"__ns:={ns}", "-r", "__node:=soleus", "-p", "diagnostics_rate:=5.0",
                            "-p", "kinematics.max_length_rate:=100.0", "-p", "kinematics_timeout:=0.0"],
                  name="infault")
    state = Collector(rclpy_node, MuscleState, f"{ns}/muscle_state", q["sensor"])
    dg = Collector(rclpy_node, DiagnosticArray, "/diagnostics", q["reliable"])
    pub = rclpy_node.create_publisher(Float64MultiArray, f"{ns}/muscle_tendon_length", q["reliable"])
    try:
        wait_until(lambda: len(state.msgs()) > 50, 30, "muscle_state", proc=p)
        d0 = wait_until(lambda: diag(dg, "infault") or diag(dg, ns), 20, "diagnostics", proc=p)[0]
        wait_until(lambda: pub.get_subscription_count() > 0, 20, "length input matched", proc=p)
        rest = float(d0["muscle_tendon_length_m"])
        for _ in range(3):
            pub.publish(Float64MultiArray(data=[0.6 * rest]))
            time.sleep(0.5)
        time.sleep(1.0)
        alive = p.alive()
        r = rate(state, 0.5) if alive else 0.0
        d = (diag(dg, "infault") or diag(dg, ns))[0]
        figures(row="input_fault", alive=alive, exit=p.proc.returncode, rate_hz=r, input_faults=d["input_faults"],
                step_errors=d["step_errors"], consecutive=d["consecutive_faults"], rest_m=rest,
                length_m=d["muscle_tendon_length_m"])
        assert alive, p.log()[-3000:]
        assert int(d["input_faults"]) >= 1, "the failed step was not blamed on the input"
        assert int(d["consecutive_faults"]) == 0
        assert abs(float(d["muscle_tendon_length_m"]) - rest) < 0.1 * rest, "not back at the last good length"
        assert r > 500
        assert "input dropped, muscle back to its last good state" in p.log()
    finally:
        rclpy_node.destroy_publisher(pub)
        state.close()
        dg.close()
