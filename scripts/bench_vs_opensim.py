#!/usr/bin/env python3
"""Cost of one myolattice soleus step against OpenSim's lumped one-muscle step, in one run.

Issue 15 asks for the bundled-soleus step's cost as a ratio to OpenSim 4.6's lumped
`DeGrooteFregly2016Muscle` model at fixed 1 ms steps, both timed on the same machine in the
same run. This script:

1. asks `myolattice validate` for its OpenSim request (the lumped equivalent of the bundled
   soleus: F_max, L_opt, alpha_opt, tendon slack length, time constants, curve shapes) and
   builds the `soleus_rigid` case with `scripts/opensim_muscle.py`'s own builder: a muscle on a
   locked slider, a step of full excitation, Runge-Kutta-Merson at a fixed 1 ms step;
2. alternates, `--rounds` times, an OpenSim run (`Manager.integrate` over `--steps` steps of
   1 ms, timed without set-up) and the criterion bench `mechanics/<--bench-id>`
   (`cargo bench --bench mechanics`), so that machine noise hits both alike;
3. prints every round, then the median of each and their ratio (myolattice / OpenSim).

Usage: bench_vs_opensim.py [--binary target/release/myolattice] [--rounds 3] [--steps 2000]
                           [--bench-id soleus_step_1ms_full_activation] [--measurement-time 3]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import opensim as osim  # noqa: E402

import opensim_muscle  # noqa: E402

UNITS = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def soleus_case(binary: Path) -> dict:
    """The lumped soleus equivalent, exactly as `myolattice validate` hands it to OpenSim."""
    with tempfile.TemporaryDirectory() as d:
        # validate exits non-zero while issue-17 bounds fail; the request is written first
        subprocess.run([str(binary), "validate", "-o", d], capture_output=True, timeout=600)
        path = Path(d) / "opensim_request.json"
        if not path.exists():
            raise SystemExit(f"{binary} validate wrote no {path.name}")
        request = json.loads(path.read_text())
    for case in request["cases"]:
        if case["name"] == "soleus_rigid":
            return case
    raise SystemExit("the OpenSim request has no `soleus_rigid` case")


def opensim_step_seconds(case: dict, steps: int) -> float:
    """Seconds per fixed 1 ms step of the lumped muscle, set-up excluded."""
    spec = case["step"]
    model, m, _coord, _extra = opensim_muscle.build(
        case, "soleus_rigid", lock_at=float(spec["length"]), excitation=float(spec["excitation"])
    )
    state = model.initSystem()
    m.setActivation(state, float(spec["initial_activation"]))
    model.equilibrateMuscles(state)
    state.setTime(0.0)
    manager = osim.Manager(model)
    manager.setIntegratorMethod(osim.Manager.IntegratorMethod_RungeKuttaMerson)
    manager.setIntegratorFixedStepSize(float(spec["dt"]))
    manager.initialize(state)
    start = time.perf_counter()
    manager.integrate(steps * float(spec["dt"]))
    return (time.perf_counter() - start) / steps


def myolattice_step_seconds(bench_id: str, measurement_time: float) -> float:
    """Criterion's point estimate for `mechanics/<bench_id>` (seconds per step)."""
    out = subprocess.run(
        [
            "cargo", "bench", "--bench", "mechanics", "--",
            "--exact", f"mechanics/{bench_id}",
            "--measurement-time", str(measurement_time), "--warm-up-time", "1",
        ],
        cwd=ROOT, capture_output=True, text=True, timeout=1800,
    )
    text = out.stdout + out.stderr
    m = re.search(rf"mechanics/{re.escape(bench_id)}\s+time:\s+\[(\S+) (\S+) (\S+) (\S+) (\S+) (\S+)\]", text)
    if out.returncode != 0 or not m:
        raise SystemExit(f"cargo bench failed or printed no estimate:\n{text[-3000:]}")
    return float(m.group(3)) * UNITS[m.group(4)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", type=Path, default=ROOT / "target" / "release" / "myolattice")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--bench-id", default="soleus_step_1ms_full_activation")
    ap.add_argument("--measurement-time", type=float, default=3.0)
    a = ap.parse_args()
    case = soleus_case(a.binary)
    ours, theirs = [], []
    for r in range(a.rounds):
        theirs.append(opensim_step_seconds(case, a.steps))
        ours.append(myolattice_step_seconds(a.bench_id, a.measurement_time))
        print(
            f"round {r + 1}: OpenSim {theirs[-1] * 1e6:8.1f} µs/step, "
            f"myolattice {ours[-1] * 1e6:8.1f} µs/step, ratio {ours[-1] / theirs[-1]:.3f}",
            flush=True,
        )
    o, t = statistics.median(ours), statistics.median(theirs)
    ratios = [x / y for x, y in zip(ours, theirs)]
    print(
        f"median: OpenSim {t * 1e6:.1f} µs/step ({1e-3 / t:.1f}x real time at 1 ms), "
        f"myolattice {o * 1e6:.1f} µs/step ({1e-3 / o:.1f}x real time); "
        f"myolattice / OpenSim = {o / t:.3f} (rounds {min(ratios):.3f}-{max(ratios):.3f}); "
        f"OpenSim {osim.__version__}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
