#!/usr/bin/env python3
"""Compare `myolattice import-osim` with OpenSim 4.6 on every muscle of a model.

For each muscle: import it (`--info`, wrapping refused unless --ignore-wrapping), and for
each coordinate the Rust reader says the path spans, compare the path length at N values
over the range (max relative error) and the moment arm at five interior values with
OpenSim's computeMomentArm and with OpenSim's own -dL/dq (max relative error, floor 1 mm).
At the default pose, also check that the independent coordinates OpenSim finds a moment arm
about (|r| > 1e-6 m) are the ones the Rust reader reports. Prints one JSON line per muscle and a
summary (counts by cause of failure) at the end.

Usage: osim_compare.py MODEL [--bin target/release/myolattice] [--ignore-wrapping]
       [--samples 21] [--muscle NAME ...]
"""

import argparse
import collections
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "myolattice"))
    ap.add_argument("--ignore-wrapping", action="store_true")
    ap.add_argument("--samples", type=int, default=21)
    ap.add_argument("--muscle", action="append", default=[])
    a = ap.parse_args()

    import opensim as osim  # after argparse, so --help works without it

    osim.Logger.removeFileSink()  # no opensim.log left in the working directory
    osim.Logger.setLevelString("error")
    model = osim.Model(a.model)
    s0 = model.initSystem()
    cset = model.getCoordinateSet()
    listing = json.loads(subprocess.run([a.bin, "import-osim", a.model], capture_output=True,
                                        text=True, check=True).stdout)
    names = a.muscle or listing["muscles"]
    five = np.linspace(0, a.samples - 1, 7).astype(int)[1:-1]
    causes = collections.Counter()
    worst = {"length": 0.0, "arm_vs_computeMomentArm": 0.0, "arm_vs_fd": 0.0}
    for name in names:
        extra = ["--ignore-wrapping"] if a.ignore_wrapping else []
        p = subprocess.run([a.bin, "import-osim", a.model, "--muscle", name, "--info",
                            "--samples", str(a.samples), *extra], capture_output=True, text=True)
        if p.returncode != 0:
            err = p.stderr.strip().splitlines()[-1]
            cause = ("PathWrap refused" if "PathWrap" in err else err.split(": unsupported ")[-1][:60])
            causes[cause] += 1
            print(json.dumps({"muscle": name, "imported": False, "error": err}))
            continue
        r = json.loads(p.stdout)
        mus = model.getMuscles().get(name)
        spanned = [c["name"] for c in r["coordinates"]]
        dependent = {osim.CoordinateCouplerConstraint.safeDownCast(model.getConstraintSet().get(i))
                     .getDependentCoordinateName() for i in range(model.getConstraintSet().getSize())
                     if osim.CoordinateCouplerConstraint.safeDownCast(model.getConstraintSet().get(i))}
        with_arm = [cset.get(i).getName() for i in range(cset.getSize())
                    if cset.get(i).getName() not in dependent
                    and abs(mus.computeMomentArm(s0, cset.get(i))) > 1e-6]
        ref = json.loads(subprocess.run(
            [sys.executable, str(ROOT / "scripts" / "osim_reference.py"), a.model, "--muscle", name,
             "--samples", str(a.samples)] + [x for c in spanned for x in ("--coordinate", c)],
            capture_output=True, text=True, check=True).stdout)["muscles"][name]
        row = {"muscle": name, "imported": True, "wraps_ignored": len(r["wrapping_ignored"]),
               "spanned": spanned, "opensim_nonzero_at_default": with_arm, "coordinates": {}}
        for c in r["coordinates"]:
            oc = ref["coordinates"][c["name"]]
            L, oL = np.asarray(c["length"]), np.asarray(oc["length"])
            ra = np.asarray(c["moment_arm"])[five]
            oa, fd = np.asarray(oc["moment_arm"])[five], np.asarray(oc["moment_arm_fd"])[five]
            e = {
                "length": float(np.max(np.abs(L - oL) / oL)),
                "arm_vs_computeMomentArm": float(np.max(np.abs(ra - oa) / np.maximum(np.abs(oa), 1e-3))),
                "arm_vs_fd": float(np.max(np.abs(ra - fd) / np.maximum(np.abs(fd), 1e-3))),
                "max_abs_arm_mm": float(np.max(np.abs(oa)) * 1e3),
            }
            row["coordinates"][c["name"]] = e
            if not r["wrapping_ignored"]:
                for k in worst:
                    worst[k] = max(worst[k], e[k])
        print(json.dumps(row))
    print(json.dumps({"summary": True, "muscles": len(names),
                      "imported": len(names) - sum(causes.values()),
                      "failed_by_cause": dict(causes),
                      "worst_over_unwrapped_muscles": worst}))


if __name__ == "__main__":
    main()
