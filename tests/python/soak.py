#!/usr/bin/env python3
"""Soak of ``myolattice node`` (issue 8, point 2): the body of scripts/soak.sh and of
tests/python/test_soak.py.

The node simulates the bundled soleus at 1 kHz with shared memory on; in this
process a Jazzy rclpy peer (Fast DDS, its own rclpy context) publishes activation
commands at 100 Hz (a slow sine between 0.1 and 0.9) and subscribes to every topic
of the node; a separate process (peers.py shm-consumer) reads every shared-memory
frame. Every second the node's resident memory is read from /proc/PID/status
(VmRSS). At the end it reports:

* RSS after warm-up and at the end, growth (KiB, %) and the least-squares slope;
* per topic: messages received vs published (the node's ``published_*`` counters
  of two /diagnostics snapshots, compared with the messages stamped between them);
* reliable topics: losses of /diagnostics (gaps in its 1 Hz stamps), markers
  (published vs received), model_info (transient local: exactly one) and of the
  activation commands (sent vs the node's ``commands_received``);
* real-time lag (the node's ``max_lag_ms`` / ``mean_lag_ms``), skipped steps,
  step errors and non-finite states, all from the node's diagnostics;
* the NaN/inf count over every received number (DDS and shared memory);
* shared-memory frames received, sequence gaps, sessions.

Must run inside an isolated network namespace (scripts/netns-run) like every DDS test:

    scripts/netns-run .venv/bin/python tests/python/soak.py --duration 600
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import signal
import sys
import tempfile
import threading
import time
from array import array
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import conftest  # noqa: E402  (paths, interface build, netns check; importing it needs pytest)
from peers import PeerProcess, ShmSandbox  # noqa: E402

NS = "/soak"
NODE = "soleus"
ACTIVATION_RATE = 100.0


def _stamp(h) -> int:
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def _finite_seq(xs) -> bool:
    import numpy as np

    if len(xs) == 0:
        return True
    return bool(np.isfinite(np.asarray(xs, dtype=float)).all())


class Topic:
    """Stamps of the messages received on one topic (compact) plus NaN count."""

    def __init__(self):
        self.stamps = array("q")
        self.non_finite = 0
        self.lock = threading.Lock()

    def add(self, stamp: int, finite: bool):
        with self.lock:
            self.stamps.append(stamp)
            if not finite:
                self.non_finite += 1

    def count_in(self, lo: int, hi: int, lo_open: bool) -> int:
        with self.lock:
            if lo_open:
                return sum(1 for s in self.stamps if lo < s <= hi)
            return sum(1 for s in self.stamps if lo <= s < hi)

    def __len__(self):
        with self.lock:
            return len(self.stamps)


class Peer:
    """The rclpy side of the soak: its own context, node, executor thread, publisher thread."""

    def __init__(self, ns: str):
        import rclpy
        import rclpy.executors
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from myolattice.msg import ActivationCommand, ControlLattice, FibreStates, ModelInfo, MuscleState
        from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                               qos_profile_sensor_data)
        from visualization_msgs.msg import MarkerArray

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("myolattice_soak_peer", context=self.ctx)
        rel = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
        self.topics = {k: Topic() for k in ("muscle_state", "tendon_force", "fibre_states", "control_lattice",
                                            "markers")}
        self.model_info = []
        self.diag = []  # (stamp, level, message, values dict)
        self.diag_non_finite = 0
        self.lock = threading.Lock()
        n = self.node
        n.create_subscription(MuscleState, f"{ns}/muscle_state", self._state, qos_profile_sensor_data)
        n.create_subscription(WrenchStamped, f"{ns}/tendon_force", self._wrench, qos_profile_sensor_data)
        n.create_subscription(FibreStates, f"{ns}/fibre_states", self._fibres, qos_profile_sensor_data)
        n.create_subscription(ControlLattice, f"{ns}/control_lattice", self._lattice, qos_profile_sensor_data)
        n.create_subscription(MarkerArray, f"{ns}/markers", self._markers, rel)
        n.create_subscription(ModelInfo, f"{ns}/model_info", self._info, latched)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._diag, rel)
        self.cmd = n.create_publisher(ActivationCommand, f"{ns}/activation", rel)
        self._Cmd = ActivationCommand
        self.sent = 0
        self.status_name = f"{ns}/{NODE}: simulation"
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(n)
        self._stop = threading.Event()
        self._pub_stop = threading.Event()
        self.spin_thread = threading.Thread(target=self._spin, daemon=True)
        self.spin_thread.start()
        self.pub_thread = None

    # -- callbacks
    def _state(self, m):
        f = m.force
        ok = all(math.isfinite(x) for x in (m.time, f.x, f.y, f.z, m.tendon_force, m.muscle_tendon_length, m.volume,
                                             m.rest_volume, m.volume_error, m.mean_excitation, m.mean_activation,
                                             m.kinetic_energy, m.potential_energy))
        self.topics["muscle_state"].add(_stamp(m.header), ok)

    def _wrench(self, m):
        w = m.wrench
        ok = all(math.isfinite(x) for x in (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
        self.topics["tendon_force"].add(_stamp(m.header), ok)

    def _fibres(self, m):
        ok = all(_finite_seq(a) for a in (m.length, m.velocity, m.pennation, m.excitation, m.activation,
                                          m.active_force, m.passive_force))
        self.topics["fibre_states"].add(_stamp(m.header), ok)

    def _lattice(self, m):
        ok = all(math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.z) for p in m.points)
        self.topics["control_lattice"].add(_stamp(m.header), ok)

    def _markers(self, m):
        ok = True
        for mk in m.markers:
            p, o, s = mk.pose.position, mk.pose.orientation, mk.scale
            if not all(math.isfinite(x) for x in (p.x, p.y, p.z, o.x, o.y, o.z, o.w, s.x, s.y, s.z)):
                ok = False
            if not all(math.isfinite(q.x) and math.isfinite(q.y) and math.isfinite(q.z) for q in mk.points):
                ok = False
            if not all(math.isfinite(c.r) and math.isfinite(c.g) and math.isfinite(c.b) and math.isfinite(c.a)
                       for c in mk.colors):
                ok = False
        stamp = _stamp(m.markers[0].header) if m.markers else 0
        self.topics["markers"].add(stamp, ok)

    def _info(self, m):
        ok = all(_finite_seq(a) for a in (m.knots_u, m.knots_v, m.knots_w)) and all(
            math.isfinite(x) for x in (m.rest_volume, m.rest_muscle_tendon_length, m.dt, m.state_rate, m.marker_rate))
        with self.lock:
            self.model_info.append((_stamp(m.header), ok))

    def _diag(self, m):
        for st in m.status:
            if st.name != self.status_name:
                continue
            values = {kv.key: kv.value for kv in st.values}
            bad = 0
            for k, v in values.items():
                try:
                    if not math.isfinite(float(v)):
                        bad += 1
                except ValueError:
                    if v.lower() in ("nan", "inf", "-inf"):
                        bad += 1
            level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
            with self.lock:
                self.diag_non_finite += bad
                self.diag.append((_stamp(m.header), level, st.message, values))

    # -- threads
    def _spin(self):
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutdown races
                if self._stop.is_set():
                    return
                raise

    def excitation(self, t: float) -> float:
        return 0.5 + 0.4 * math.sin(2 * math.pi * 0.25 * t)

    def _publish(self):
        period = 1.0 / ACTIVATION_RATE
        t0 = time.monotonic()
        next_t = t0
        while not self._pub_stop.is_set():
            m = self._Cmd()
            m.excitation = [self.excitation(time.monotonic() - t0)]
            self.cmd.publish(m)
            self.sent += 1
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                self._pub_stop.wait(delay)
            elif delay < -0.5:  # far behind (loaded machine): do not burst
                next_t = time.monotonic()

    def start_publishing(self):
        self.pub_thread = threading.Thread(target=self._publish, daemon=True)
        self.pub_thread.start()

    def stop_publishing(self):
        self._pub_stop.set()
        if self.pub_thread is not None:
            self.pub_thread.join(timeout=5)

    def diagnostics(self):
        with self.lock:
            return list(self.diag)

    def close(self):
        self.stop_publishing()
        self._stop.set()
        self.spin_thread.join(timeout=5)
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        self.ctx.try_shutdown()


def read_rss_kib(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except (OSError, ValueError):
        return None
    return None


def _slope_kib_per_min(samples):
    if len(samples) < 3:
        return 0.0
    ts = [t for t, _ in samples]
    rs = [r for _, r in samples]
    mt, mr = sum(ts) / len(ts), sum(rs) / len(rs)
    den = sum((t - mt) ** 2 for t in ts)
    if den == 0:
        return 0.0
    return 60.0 * sum((t - mt) * (r - mr) for t, r in zip(ts, rs)) / den


def run(duration: float = 600.0, warmup: float = 10.0, workdir: Path | None = None, log=print,
        extra_ros_args: list[str] | None = None) -> dict:
    """Runs the soak for `duration` s after warm-up starts counting; returns the figures."""
    if not conftest.in_isolated_netns():
        raise RuntimeError("the soak speaks DDS: run it inside scripts/netns-run")
    if not conftest.BIN.exists():
        raise RuntimeError(f"{conftest.BIN} not built (cargo build --release)")
    conftest.activate_install(conftest.build_interfaces())
    workdir = Path(workdir or tempfile.mkdtemp(prefix="myolattice-soak-"))
    workdir.mkdir(parents=True, exist_ok=True)
    sb = ShmSandbox("soak")
    env = dict(os.environ)
    env.setdefault("RUST_LOG", "info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn")
    env.setdefault("ROS_DISTRO", "jazzy")
    env.setdefault("ROS_DOMAIN_ID", str(conftest.DOMAIN_ID))
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    argv = [str(conftest.BIN), "node", "--ros-args", "-r", f"__ns:={NS}", "-r", f"__node:={NODE}",
            *sb.node_params(), *(extra_ros_args or [])]
    peer = None
    consumer = None
    node = None
    result: dict = {"duration_s": duration, "warmup_s": warmup, "workdir": str(workdir)}
    try:
        peer = Peer(NS)
        node = conftest.NodeProcess(argv, workdir / "node.log", env)
        t_node = time.monotonic()
        log(f"[soak] node PID {node.pid}, domain {env['ROS_DOMAIN_ID']}, shm prefix {sb.prefix}, log {node.log_path}")
        rss: list[tuple[float, int]] = []
        rss_stop = threading.Event()

        def sample_rss():
            while not rss_stop.is_set():
                r = read_rss_kib(node.pid)
                if r is not None:
                    rss.append((time.monotonic() - t_node, r))
                rss_stop.wait(1.0)

        rss_thread = threading.Thread(target=sample_rss, daemon=True)
        rss_thread.start()
        conftest.wait_until(lambda: "shared memory: iceoryx2 service" in node.log(), 60, "node's shm publisher",
                            proc=node)
        consumer = PeerProcess("shm-consumer", "--service", f"{NS}/{NODE}/shm_state", "--prefix", sb.prefix,
                               "--root", sb.root, "--report", "1.0", log_path=workdir / "shm-consumer.log")
        consumer.wait_ready(30)
        conftest.wait_until(lambda: peer.cmd.get_subscription_count() > 0, 30, "node's activation subscription",
                            proc=node)
        conftest.wait_until(lambda: len(peer.topics["markers"]) > 0 and len(peer.topics["muscle_state"]) > 0
                            and peer.diagnostics(), 30, "markers, muscle_state and diagnostics", proc=node)
        peer.start_publishing()
        t_start = time.monotonic()
        first_diag = len(peer.diagnostics())  # snapshots from here on: every stream is matched
        log(f"[soak] all peers matched {t_start - t_node:.1f} s after node start; running {duration:.0f} s")
        next_log = t_start + 60
        while time.monotonic() - t_start < duration:
            if not node.alive():
                raise AssertionError(f"node exited ({node.proc.returncode}):\n{node.log()[-4000:]}")
            if not consumer.alive():
                raise AssertionError(f"shm consumer exited:\n{consumer.stderr()[-3000:]}")
            time.sleep(0.5)
            if time.monotonic() >= next_log:
                next_log += 60
                d = peer.diagnostics()
                v = d[-1][3] if d else {}
                log(f"[soak] {time.monotonic() - t_start:5.0f} s: RSS {rss[-1][1] if rss else '?'} KiB, "
                    f"steps {v.get('steps')}, max lag {v.get('max_lag_ms')} ms, skipped {v.get('skipped_steps')}, "
                    f"shm frames {(consumer.last() or {}).get('frames')}")
        t_end = time.monotonic()
        t_end_wall = time.time_ns()  # node stamps follow the wall clock
        peer.stop_publishing()
        sent = peer.sent
        # Two more diagnostics periods so the last commands are counted.
        n_diag = len(peer.diagnostics())
        conftest.wait_until(lambda: len(peer.diagnostics()) >= n_diag + 2, 10, "final diagnostics", proc=node)
        rss_stop.set()
        rss_thread.join(timeout=5)
        cons = consumer.stop()
        shm_summary = consumer.last("done") or consumer.last("status") or {}
        rc = node.stop(signal.SIGINT, timeout=15)
        node_log = node.log()
        result.update(figures(peer, rss, t_node, t_start, t_end, warmup, sent, shm_summary, first_diag, t_end_wall))
        result["node_exit_code"] = rc
        result["consumer_exit_code"] = cons
        result["node_log_panics"] = node_log.count("panicked")
        result["node_log_errors"] = sum(1 for ln in node_log.splitlines() if " ERROR " in ln)
        return result
    finally:
        if consumer is not None and consumer.alive():
            consumer.kill()
        if node is not None and node.alive():
            node.stop(signal.SIGINT, timeout=15)
        if peer is not None:
            peer.close()
        left = sb.cleanup()
        result["shm_leftovers_removed"] = left


def figures(peer: Peer, rss, t_node, t_start, t_end, warmup, sent, shm_summary, first_diag: int = 0,
            t_end_wall: int | None = None) -> dict:
    diag = peer.diagnostics()
    out: dict = {}
    # --- memory
    warm_t = (t_start - t_node) + warmup
    after = [(t, r) for t, r in rss if t >= warm_t]
    if after:
        r0, r1 = after[0][1], after[-1][1]
        out["rss_start_kib"] = rss[0][1]
        out["rss_warmup_kib"] = r0
        out["rss_end_kib"] = r1
        out["rss_max_after_warmup_kib"] = max(r for _, r in after)
        out["rss_growth_kib"] = r1 - r0
        out["rss_growth_pct"] = 100.0 * (r1 - r0) / r0
        out["rss_slope_kib_per_min"] = _slope_kib_per_min(after)
        out["rss_samples"] = len(rss)
        # The node trims its heap every 2 s and DDS buffers come and go, so single samples swing
        # by a few MiB. A leak raises the floor the trims return to: compare the lowest RSS of
        # the first and of the last 10 s after warm-up.
        t0, t1 = after[0][0], after[-1][0]
        first = [r for t, r in after if t <= t0 + 10.0]
        last = [r for t, r in after if t >= t1 - 10.0]
        out["rss_floor_first_kib"] = min(first)
        out["rss_floor_last_kib"] = min(last)
        out["rss_floor_growth_kib"] = min(last) - min(first)
    # --- diagnostics snapshots: losses of /diagnostics itself (1 Hz stamps)
    stamps = [d[0] for d in diag]
    period_ns = 1e9  # diagnostics_rate 1 Hz
    lost = sum(max(0, round((b - a) / period_ns) - 1) for a, b in zip(stamps, stamps[1:]))
    out["diagnostics_received"] = len(diag)
    out["diagnostics_lost"] = lost
    out["diagnostics_max_gap_s"] = max(((b - a) / 1e9 for a, b in zip(stamps, stamps[1:])), default=0.0)
    first, last = diag[min(first_diag, len(diag) - 2)], diag[-1]
    v0, v1 = first[3], last[3]
    # --- per topic: received vs published between the first and last snapshot
    topics = {}
    for key, counter, lo_open in (("muscle_state", "published_muscle_state", True),
                                  ("tendon_force", "published_tendon_force", True),
                                  ("fibre_states", "published_fibre_states", True),
                                  ("control_lattice", "published_control_lattice", True),
                                  ("markers", "published_markers", False)):
        expected = int(v1[counter]) - int(v0[counter])
        got = peer.topics[key].count_in(first[0], last[0], lo_open)
        topics[key] = {"received": got, "expected": expected, "received_total": len(peer.topics[key]),
                       "loss_pct": 100.0 * (expected - got) / expected if expected else 0.0,
                       "non_finite": peer.topics[key].non_finite}
    out["topics"] = topics
    out["markers_lost"] = topics["markers"]["expected"] - topics["markers"]["received"]
    with peer.lock:
        info = list(peer.model_info)
    out["model_info_received"] = len(info)
    # --- commands
    out["commands_sent"] = sent
    out["commands_received"] = int(v1["commands_received"])
    out["commands_accepted"] = int(v1["commands_accepted"])
    out["commands_lost"] = sent - int(v1["commands_received"])
    # --- lag, skipped steps, faults (diagnostics after warm-up)
    # the first `warmup` seconds of the run (first snapshot = start of the peer's stream)
    warm = [d for d in diag if d[0] >= first[0] + int(warmup * 1e9)] or diag[-1:]
    lags = [float(d[3]["max_lag_ms"]) for d in warm]
    means = [float(d[3]["mean_lag_ms"]) for d in warm]
    out["max_lag_ms"] = max(lags)
    out["max_lag_ms_incl_warmup"] = max(float(d[3]["max_lag_ms"]) for d in diag)
    out["mean_lag_ms"] = sum(means) / len(means)
    out["skipped_steps"] = int(v1["skipped_steps"])
    out["skipped_steps_after_warmup"] = int(v1["skipped_steps"]) - int(warm[0][3]["skipped_steps"])
    out["overrun_events"] = int(v1["overrun_events"])
    out["steps"] = int(v1["steps"])
    out["step_errors"] = int(v1["step_errors"])
    out["non_finite_states"] = int(v1["non_finite_states"])
    out["publish_errors"] = int(v1["publish_errors"])
    out["stale_events"] = int(v1["stale_events"])  # incl. the one after the peer stops publishing
    during = [d for d in diag if t_end_wall is None or d[0] < t_end_wall]
    out["stale_events_during_run"] = int(during[-1][3]["stale_events"]) if during else 0
    out["diag_levels"] = {str(k): sum(1 for d in diag if d[1] == k) for k in sorted({d[1] for d in diag})}
    out["diag_messages"] = sorted({d[2] for d in diag})
    out["soak_wall_s"] = t_end - t_start
    # --- NaN
    nan = sum(t["non_finite"] for t in topics.values()) + peer.diag_non_finite
    nan += sum(1 for _, ok in info if not ok)
    out["shm"] = shm_summary
    out["nan_dds"] = nan
    out["nan_shm_frames"] = int(shm_summary.get("non_finite", 0))
    out["nan_total"] = nan + out["nan_shm_frames"]
    return out


def report(r: dict) -> str:
    lines = [f"soak: {r['soak_wall_s']:.0f} s at 1 kHz (bundled soleus), warm-up {r['warmup_s']:.0f} s, "
             f"{r['steps']} steps, node exit {r['node_exit_code']}"]
    lines.append(f"  RSS: first sample {r['rss_start_kib']} KiB, after warm-up {r['rss_warmup_kib']} KiB, end "
                 f"{r['rss_end_kib']} KiB, max {r['rss_max_after_warmup_kib']} KiB; growth {r['rss_growth_kib']:+d} KiB "
                 f"({r['rss_growth_pct']:+.2f} %), slope {r['rss_slope_kib_per_min']:+.1f} KiB/min "
                 f"({r['rss_samples']} samples); floor (lowest of the first / last 10 s) "
                 f"{r['rss_floor_first_kib']} -> {r['rss_floor_last_kib']} KiB ({r['rss_floor_growth_kib']:+d} KiB)")
    lines.append("  topic               received   expected   not received (best effort: the rclpy peer drops under load)")
    for k, t in r["topics"].items():
        lines.append(f"  {k:<18} {t['received']:>9} {t['expected']:>10} {t['loss_pct']:>6.2f} %")
    lines.append(f"  reliable: /diagnostics {r['diagnostics_received']} received, {r['diagnostics_lost']} lost "
                 f"(max gap {r['diagnostics_max_gap_s']:.3f} s); markers {r['markers_lost']} lost; model_info "
                 f"{r['model_info_received']} received (expected 1); activation commands sent {r['commands_sent']}, "
                 f"received by the node {r['commands_received']} ({r['commands_lost']} lost)")
    lines.append(f"  lag: max {r['max_lag_ms']:.3f} ms after warm-up ({r['max_lag_ms_incl_warmup']:.3f} ms incl. "
                 f"warm-up), mean {r['mean_lag_ms']:.3f} ms; skipped steps {r['skipped_steps']} "
                 f"({r['skipped_steps_after_warmup']} after warm-up, {r['overrun_events']} overrun events)")
    lines.append(f"  faults: step_errors {r['step_errors']}, non_finite_states {r['non_finite_states']}, "
                 f"publish_errors {r['publish_errors']}, stale_events {r['stale_events_during_run']} during the run "
                 f"({r['stale_events']} incl. the end), diagnostic levels "
                 f"{r['diag_levels']} {r['diag_messages']}; log: {r['node_log_errors']} ERROR lines, "
                 f"{r['node_log_panics']} panics")
    s = r["shm"]
    lines.append(f"  shm: {s.get('frames')} frames, {s.get('gaps')} sequence gaps, sessions {len(s.get('sessions', []))}, "
                 f"max silence {s.get('max_silence_s')} s, non-finite frames {s.get('non_finite')}")
    lines.append(f"  NaN/inf values received: {r['nan_total']} (DDS {r['nan_dds']}, shm {r['nan_shm_frames']})")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=600.0, help="seconds (default 600)")
    p.add_argument("--warmup", type=float, default=10.0)
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.add_argument("--workdir", type=Path, default=None)
    args = p.parse_args(argv)
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(random.randint(1, 200))
    # UDP only, as in conftest.py: no Fast DDS shared-memory segments left behind in /dev/shm
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    r = run(args.duration, args.warmup, args.workdir)
    print(report(r))
    if args.json:
        args.json.write_text(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
