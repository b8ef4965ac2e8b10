"""Cross-check of `myolattice import-osim --info` against OpenSim 4.6 (PyPI `opensim`).

On the hand-written model tests/data/osim/leg2d.osim (a welded pelvis, a pin hip, a
CustomJoint knee with spline-driven translations and rotation, a patella on a CustomJoint
coupled to the knee angle, a pin ankle between offset frames, a welded foot; PathPoint,
ConditionalPathPoint and MovingPathPoint with SimmSpline, NaturalCubicSpline, Constant,
LinearFunction, PiecewiseLinearFunction and MultiplierFunction; three muscle types) the
Rust evaluation of each muscle's path must match OpenSim's `GeometryPath` length within
0.1 % at 21 values of every spanned coordinate, and `computeMomentArm` within 5 % at five
values over each coordinate's range. OpenSim runs in a child process
(scripts/osim_reference.py), so this process never imports it.

Environment: MYOLATTICE_BIN (default <root>/target/release/myolattice),
MYOLATTICE_ROOT (default two levels above this file).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))
MODEL = ROOT / "tests" / "data" / "osim" / "leg2d.osim"
REFERENCE = ROOT / "scripts" / "osim_reference.py"
MUSCLES = ["vas_int", "bifem_lh", "gas_med", "soleus", "tib_ant", "ext_hal"]
# Muscles with a MovingPathPoint between two other points: OpenSim 4.6's computeMomentArm
# disagrees with the derivative of OpenSim's own path length for these (by 15-100 %, see
# test_opensim_moment_arm_of_mid_path_moving_points_is_not_its_length_derivative), so their
# moment arms are compared with OpenSim's central difference of its lengths instead.
MID_PATH_MOVING = {"tib_ant", "ext_hal"}
# five angles inside each range (of the 21 samples): OpenSim's clamped coordinates and its
# assembler spoil its own finite differences at the range ends
FIVE = [2, 6, 10, 14, 18]
SAMPLES = 21  # every 5th of 21 evenly spaced values is one of 5 evenly spaced values
LENGTH_TOL = 1e-3  # relative
ARM_TOL = 0.05  # relative
# Absolute floor of the moment-arm comparison: OpenSim satisfies the patella's coupler
# by assembly, to about 1e-5 rad, which moves lengths by ~5e-7 m (seen at the knee's end of
# range); 10 µm is 0.02-0.1 % of the moment arms compared here.
ARM_FLOOR = 1e-5


def run_bin(*args, check=True):
    if not BIN.exists():
        pytest.fail(f"myolattice binary not found at {BIN} (set MYOLATTICE_BIN)")
    p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, timeout=60)
    if check and p.returncode != 0:
        pytest.fail(f"myolattice {' '.join(map(str, args))} failed:\n{p.stderr}")
    return p


def rust_info(muscle, *extra):
    p = run_bin("import-osim", MODEL, "--muscle", muscle, "--info", "--samples", SAMPLES, *extra)
    return json.loads(p.stdout)


@pytest.fixture(scope="module")
def reference():
    p = subprocess.run(
        [sys.executable, str(REFERENCE), str(MODEL), "--samples", str(SAMPLES)]
        + [a for m in MUSCLES + ["semimem_wrapped"] for a in ("--muscle", m)],
        capture_output=True, text=True, timeout=120,
    )
    if p.returncode != 0:
        pytest.fail(f"osim_reference.py failed:\n{p.stderr}")
    return json.loads(p.stdout)["muscles"]


@pytest.mark.parametrize("muscle", MUSCLES)
def test_parameters_match_opensim(reference, muscle):
    r, o = rust_info(muscle), reference[muscle]
    assert r["type"] == o["type"]
    for k in ["max_isometric_force", "optimal_fiber_length", "pennation_angle_at_optimal",
              "tendon_slack_length"]:
        assert r[k] == pytest.approx(o[k], rel=1e-12), k


@pytest.mark.parametrize("muscle", MUSCLES)
def test_spanned_coordinates_are_opensims(reference, muscle):
    """The coordinates Rust says the path spans are those OpenSim finds a moment arm about."""
    r, o = rust_info(muscle), reference[muscle]
    spanned = {c["name"] for c in r["coordinates"]}
    with_arm = {n for n, c in o["coordinates"].items() if np.max(np.abs(c["moment_arm"])) > 1e-6}
    assert spanned == with_arm


@pytest.mark.parametrize("muscle", MUSCLES)
def test_lengths_within_0p1_percent(reference, muscle):
    r, o = rust_info(muscle), reference[muscle]
    assert r["length_at_default"] == pytest.approx(o["length_at_default"], rel=LENGTH_TOL)
    for c in r["coordinates"]:
        oc = o["coordinates"][c["name"]]
        np.testing.assert_allclose(c["q"], oc["q"], rtol=0, atol=1e-12)
        # OpenSim's assembler leaves the coordinate within 1e-4 of the value asked for
        np.testing.assert_allclose(oc["q_assembled"], oc["q"], rtol=0, atol=1e-4)
        np.testing.assert_allclose(c["length"], oc["length"], rtol=LENGTH_TOL, atol=0,
                                   err_msg=f"{muscle} over {c['name']}")


@pytest.mark.parametrize("muscle", MUSCLES)
def test_moment_arms_at_five_angles_within_5_percent(reference, muscle):
    r, o = rust_info(muscle), reference[muscle]
    assert r["coordinates"], "a muscle spans at least one coordinate"
    key = "moment_arm_fd" if muscle in MID_PATH_MOVING else "moment_arm"
    for c in r["coordinates"]:
        oc = o["coordinates"][c["name"]]
        ra = np.asarray(c["moment_arm"])[FIVE]
        oa = np.asarray(oc[key])[FIVE]
        assert np.max(np.abs(oa)) > 0.005, "compare moment arms of at least 5 mm somewhere"
        err = np.abs(ra - oa)
        assert np.all(err <= ARM_TOL * np.abs(oa) + ARM_FLOOR), (
            f"{muscle} about {c['name']} vs OpenSim {key}: rust {ra}, opensim {oa}")


@pytest.mark.parametrize("muscle", sorted(set(MUSCLES) - MID_PATH_MOVING))
def test_opensim_moment_arm_is_its_length_derivative(reference, muscle):
    """Where the two OpenSim figures agree, either could be the reference."""
    for name, oc in reference[muscle]["coordinates"].items():
        a, fd = np.asarray(oc["moment_arm"])[FIVE], np.asarray(oc["moment_arm_fd"])[FIVE]
        assert np.all(np.abs(a - fd) <= ARM_TOL * np.abs(a) + ARM_FLOOR), (muscle, name, a, fd)


@pytest.mark.parametrize("muscle", sorted(MID_PATH_MOVING))
def test_opensim_moment_arm_of_mid_path_moving_points_is_not_its_length_derivative(reference, muscle):
    """Documents why MID_PATH_MOVING muscles use OpenSim's finite difference: its
    computeMomentArm is off its own -dL/dq by more than 10 % at some of the five angles."""
    oc = reference[muscle]["coordinates"]["ankle_angle"]
    a, fd = np.asarray(oc["moment_arm"])[FIVE], np.asarray(oc["moment_arm_fd"])[FIVE]
    assert np.max(np.abs(a - fd) / np.maximum(np.abs(fd), 1e-3)) > 0.10, (a, fd)


def test_wrapping_refused_by_default_and_ignored_on_request(reference):
    p = run_bin("import-osim", MODEL, "--muscle", "semimem_wrapped", "--info", check=False)
    assert p.returncode != 0
    for word in ["leg2d.osim", "semimem_wrapped", "semimem-wrap", "femur_condyles", "WrapCylinder"]:
        assert word in p.stderr, (word, p.stderr)
    r = rust_info("semimem_wrapped", "--ignore-wrapping")
    assert any("femur_condyles" in w and "ignored" in w for w in r["warnings"])
    # a straight path is never longer than OpenSim's wrapped one
    o = reference["semimem_wrapped"]
    for c in r["coordinates"]:
        # (1e-6 m: OpenSim's assembly error near the range ends, ~5e-7 m in length)
        assert np.all(np.asarray(c["length"]) <= np.asarray(o["coordinates"][c["name"]]["length"]) + 1e-6)


def test_missing_muscle_lists_the_available_ones():
    p = run_bin("import-osim", MODEL, "--muscle", "no_such", "--info", check=False)
    assert p.returncode != 0
    assert "no_such" in p.stderr and all(m in p.stderr for m in MUSCLES)
