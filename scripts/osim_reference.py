#!/usr/bin/env python3
"""OpenSim 4.6 reference for `myolattice import-osim`: a muscle's path length and moment arms.

Loads MODEL with the opensim wheel, and for each muscle asked for and each coordinate
(independent, i.e. not the dependent side of a CoordinateCouplerConstraint) sets that
coordinate to N values spread evenly over its range (end points included; every other
coordinate at its default, constraints enforced) and records `GeometryPath` length and
`Muscle.computeMomentArm`, and OpenSim's own central difference of its lengths,
-(L(q+h) - L(q-h))/(2h) with h = 1e-4 (meaningful inside the range only: OpenSim clamps at its ends). Also the
value the coordinate has after OpenSim's assembly (a locked coordinate is unlocked and
set without assembly, or it would not move) (`q_assembled`: the coupler is satisfied by
an assembler, which leaves coordinates ~1e-5 off the value asked for near range ends).
Prints JSON:

    {"file": ..., "muscles": {NAME: {"type": ..., "max_isometric_force": ...,
        "coordinates": {COORD: {"q": [...], "q_assembled": [...], "length": [...],
                                "moment_arm": [...], "moment_arm_fd": [...]}}}}}

Usage: osim_reference.py MODEL [--muscle NAME ...] [--samples N] [--coordinate C ...]
(no --muscle: every muscle; no --coordinate: every independent coordinate).
"""

import argparse
import json
import sys

import numpy as np
import opensim as osim


FD_STEP = 1e-4


def dependent_coordinates(model):
    """Names of coordinates set by an enforced CoordinateCouplerConstraint."""
    out = set()
    cs = model.getConstraintSet()
    for i in range(cs.getSize()):
        c = osim.CoordinateCouplerConstraint.safeDownCast(cs.get(i))
        if c is not None and c.isEnforced(model.getWorkingState()):
            out.add(c.getDependentCoordinateName())
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--muscle", action="append", default=[])
    ap.add_argument("--coordinate", action="append", default=[])
    ap.add_argument("--samples", type=int, default=11)
    a = ap.parse_args()

    osim.Logger.removeFileSink()  # no opensim.log left in the working directory
    osim.Logger.setLevelString("error")
    model = osim.Model(a.model)
    s0 = model.initSystem()
    dependent = dependent_coordinates(model)
    cset = model.getCoordinateSet()
    coords = [cset.get(i) for i in range(cset.getSize())]
    coords = [c for c in coords if c.getName() not in dependent]
    if a.coordinate:
        coords = [c for c in coords if c.getName() in a.coordinate]
    muscles = model.getMuscles()
    names = a.muscle or [muscles.get(i).getName() for i in range(muscles.getSize())]
    out = {"file": a.model, "opensim": osim.__version__, "muscles": {}}
    for name in names:
        mus = muscles.get(name)
        entry = {
            "type": mus.getConcreteClassName(),
            "max_isometric_force": mus.getMaxIsometricForce(),
            "optimal_fiber_length": mus.getOptimalFiberLength(),
            "pennation_angle_at_optimal": mus.getPennationAngleAtOptimalFiberLength(),
            "tendon_slack_length": mus.getTendonSlackLength(),
            "length_at_default": mus.getLength(s0),
            "coordinates": {},
        }
        for c in coords:
            lo, hi = c.getRangeMin(), c.getRangeMax()
            qs = np.linspace(lo, hi, a.samples) if a.samples > 1 else np.array([0.5 * (lo + hi)])
            row = {"q": [], "q_assembled": [], "length": [], "moment_arm": [], "moment_arm_fd": []}

            locked = c.getLocked(s0)

            def set_value(s, q):
                # A locked coordinate stays where it is through OpenSim's assembly even when
                # unlocked in the state: set it without assembling (locked coordinates take part
                # in no coupler in the models read here).
                if locked:
                    c.setLocked(s, False)
                    c.setValue(s, float(q), False)
                else:
                    c.setValue(s, float(q))
                model.realizePosition(s)

            def length_at(q):
                s = osim.State(s0)
                c.setClamped(s, False)
                set_value(s, q)
                return mus.getLength(s)

            for q in qs:
                s = osim.State(s0)
                set_value(s, q)
                row["q"].append(float(q))
                row["q_assembled"].append(c.getValue(s))
                row["length"].append(mus.getLength(s))
                row["moment_arm"].append(mus.computeMomentArm(s, c))
                row["moment_arm_fd"].append(-(length_at(q + FD_STEP) - length_at(q - FD_STEP)) / (2 * FD_STEP))
            entry["coordinates"][c.getName()] = row
        out["muscles"][name] = entry
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
