"""Latency and rate benchmark of the node on loopback (runs in the suite, ~8 s).

(tendon_force carries the same stamps and values as muscle_state at the same rate;
it is left out here to keep the Python peer's load down.)

Latency: an rclpy peer publishes an ActivationCommand that changes the excitation
and timestamps it; the first `muscle_state` whose `mean_excitation` equals the new
value ends the measurement (activation in → next force out). It includes rclpy's
own overhead on both ends. Rates: messages per second received per topic during
the run, at the 1 kHz simulation. Figures go to build/bench/ros-latency.json and
to stdout (pytest -s).
"""

import json
import statistics
import threading
import time

from conftest import ROOT, wait_until


def test_latency_and_rates(node_proc, rclpy_node):
    from myolattice.msg import ActivationCommand, ControlLattice, FibreStates, MuscleState
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from diagnostic_msgs.msg import DiagnosticArray
    from visualization_msgs.msg import MarkerArray

    n = rclpy_node
    p = node_proc(ros_args=["-r", "__ns:=/bench", "-p", "input_timeout:=5.0"])
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    lock = threading.Lock()
    pending = {"value": None, "t": 0.0}
    latencies = []
    counts = {"muscle_state": 0, "fibre_states": 0, "control_lattice": 0, "markers": 0}
    window = {"on": False}

    def on_state(m):
        t = time.perf_counter()
        with lock:
            if window["on"]:
                counts["muscle_state"] += 1
            v = pending["value"]
            if v is not None and abs(m.mean_excitation - v) < 1e-12:
                latencies.append(t - pending["t"])
                pending["value"] = None

    def counter(name):
        def cb(_m):
            with lock:
                if window["on"]:
                    counts[name] += 1
        return cb

    subs = [
        n.create_subscription(MuscleState, "/bench/muscle_state", on_state, qos_profile_sensor_data),
        n.create_subscription(FibreStates, "/bench/fibre_states", counter("fibre_states"), qos_profile_sensor_data),
        n.create_subscription(ControlLattice, "/bench/control_lattice", counter("control_lattice"), qos_profile_sensor_data),
        n.create_subscription(MarkerArray, "/bench/markers", counter("markers"), reliable),
    ]
    diags = []

    def on_diag(d):
        for st in d.status:
            if st.name.startswith("/bench/myolattice"):
                with lock:
                    diags.append((time.perf_counter(), {kv.key: kv.value for kv in st.values}))

    subs.append(n.create_subscription(DiagnosticArray, "/diagnostics", on_diag, reliable))
    pub = n.create_publisher(ActivationCommand, "/bench/activation", reliable)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0 and n.count_publishers("/bench/muscle_state") > 0, 30,
                   "discovery", proc=p)
        time.sleep(1.0)
        cycles = 60
        window["on"] = True
        t_window = time.perf_counter()
        for k in range(cycles):
            v = 0.1 + 0.5 * k / cycles  # a new value each time: only this command can match
            m = ActivationCommand()
            m.excitation = [v]
            with lock:
                pending["value"] = v
                pending["t"] = time.perf_counter()
            pub.publish(m)
            time.sleep(0.1)
        with lock:
            window["on"] = False
        dur = time.perf_counter() - t_window
        lat_ms = sorted(x * 1e3 for x in latencies)
        assert len(lat_ms) >= cycles * 0.7, f"{len(lat_ms)} of {cycles} commands seen in muscle_state"
        q = statistics.quantiles(lat_ms, n=100)
        rates = {k: v / dur for k, v in counts.items()}
        # The node's own publish counters (diagnostics, 1 Hz) over the window.
        with lock:
            d = [x for x in diags if x[0] >= t_window - 1.0]
        node_rates = {}
        if len(d) >= 2:
            (ta, a), (tb, b) = d[0], d[-1]
            span = tb - ta
            for k in ("steps", "published_muscle_state", "published_tendon_force", "published_fibre_states",
                      "published_control_lattice", "published_markers"):
                node_rates[k] = (int(b[k]) - int(a[k])) / span
            node_rates["skipped_steps"] = int(b["skipped_steps"]) - int(a["skipped_steps"])
        result = {
            "commands": cycles,
            "latency_ms": {"p50": q[49], "p99": q[98], "min": lat_ms[0], "max": lat_ms[-1]},
            "received_rates_hz": rates,
            "node_publish_rates_hz": node_rates,
            "window_s": dur,
        }
        out = ROOT / "build" / "bench"
        out.mkdir(parents=True, exist_ok=True)
        (out / "ros-latency.json").write_text(json.dumps(result, indent=2))
        print("ROS latency/rates:", json.dumps(result))
        # Loose smoke bound: this peer is Python on a possibly loaded 2-core machine;
        # tests/node_dds.rs measures the same path with a Rust peer.
        assert q[49] < 100.0, result
        # Loose bounds: the machine may be loaded; the figures are the point.
        assert rates["muscle_state"] > 200, result
        assert 20 < rates["fibre_states"] < 150, result
        assert rates["markers"] < 20, result
        if node_rates:
            assert node_rates["published_muscle_state"] > 0.8 * node_rates["steps"], result
    finally:
        for s in subs:
            n.destroy_subscription(s)
        n.destroy_publisher(pub)
