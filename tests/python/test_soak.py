"""The 60-second soak of the node (issue 8, point 2), part of the normal suite.

The body is tests/python/soak.py (scripts/soak.sh runs the same code for 10 minutes).
The node runs the bundled soleus at 1 kHz with shared memory on, an rclpy peer
publishes activations at 100 Hz and reads every topic, a separate process reads
every shared-memory frame. MYOLATTICE_SOAK_SECONDS changes the duration.

Bounds (chosen for a loaded 2-core machine; the figures are printed):
* the floor of resident memory (lowest RSS of the first and the last 10 s after the 10 s warm-up) grows by less than RSS_GROWTH_MAX_KIB (2 MiB);
* reliable topics lose nothing: /diagnostics, markers, model_info (one, latched),
  and every activation command sent reaches the node;
* the node's own max real-time lag after warm-up below MAX_LAG_MS (200 ms);
* not one NaN/inf in any received value, DDS or shared memory; no step error.
"""

from __future__ import annotations

import os

from conftest import require_binary, require_netns

import soak

DURATION = float(os.environ.get("MYOLATTICE_SOAK_SECONDS", "60"))
# Growth of the RSS floor (the lowest sample of the first and of the last 10 s after warm-up):
# the node trims its heap every 2 s, so single samples swing by 2-5 MiB (seen in CI), while the
# floor moved by -1.0 MiB in a local run. The windows' centres are about 40 s apart at the default
# 60 s, so a leak of 52 B per step (1 kHz) raises the floor by 2 MiB and fails this bound.
RSS_GROWTH_MAX_KIB = 2048
MAX_LAG_MS = 200.0


def test_soak(ros_ws, tmp_path):
    require_netns()
    require_binary()
    r = soak.run(DURATION, warmup=10.0, workdir=tmp_path, log=print)
    print("\n" + soak.report(r))
    assert r["node_exit_code"] == 0, "node did not stop cleanly on SIGINT"
    assert r["node_log_panics"] == 0
    # memory flat after warm-up
    assert r["rss_floor_growth_kib"] < RSS_GROWTH_MAX_KIB, r
    # reliable topics lose nothing
    assert r["diagnostics_lost"] == 0, r
    assert r["markers_lost"] == 0, r["topics"]["markers"]
    assert r["model_info_received"] == 1
    assert r["commands_lost"] == 0 and r["commands_accepted"] == r["commands_received"], r
    assert r["stale_events_during_run"] == 0  # the 100 Hz stream never went stale
    # every topic flowed (best effort may drop a little on a loaded machine)
    for k, t in r["topics"].items():
        assert t["received"] > 0.5 * t["expected"] > 0, (k, t)
    # real time
    assert r["max_lag_ms"] < MAX_LAG_MS, r
    # numerics
    assert r["nan_total"] == 0, r
    assert r["step_errors"] == 0 and r["non_finite_states"] == 0
    # shared memory: one session, every frame finite, most frames received
    shm = r["shm"]
    assert len(shm["sessions"]) == 1 and shm["frames"] > 0.5 * r["steps"] * (DURATION / (DURATION + 15)), shm
    assert shm["non_finite"] == 0
