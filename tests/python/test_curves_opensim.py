"""Cross-check of `myolattice curves` against OpenSim 4.6 (PyPI `opensim`).

The CSVs written by the Rust binary are compared with
`OpenSim::DeGrooteFregly2016Muscle`'s own curve functions to 1e-9, and the
activation trace against OpenSim's activation state derivative and against a
scipy `solve_ivp` integration of the same ODE.

A second group of tests needs only numpy/scipy: an independent re-implementation
of the published formulas (De Groote et al. 2016 with OpenSim's constants) and
the published reference values.

Environment: MYOLATTICE_BIN (default <root>/target/release/myolattice),
MYOLATTICE_ROOT (default two levels above this file).
"""

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))

TOL = 1e-9

# Curve constants of OpenSim 4.x DeGrooteFregly2016Muscle.h, re-typed here.
B = [
    (0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
    (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
    (0.1, 1.0, 0.353553390593274, 0.0),
]
D1, D2, D3, D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912
KPE, LMIN = 4.0, 0.2

# (extra CLI args, e0, width scale)
CASES = {
    "default": ([], 0.6, 1.0),
    "shaped": (
        [
            "--passive-strain", "0.45",
            "--active-width-scale", "1.4",
            "--l-min", "0.1",
            "--l-max", "2.0",
            "--v-min", "-1.2",
            "--v-max", "1.2",
            "--samples", "241",
        ],
        0.45,
        1.4,
    ),
}


def run_curves(out: Path, extra):
    if not BIN.exists():
        pytest.fail(f"myolattice binary not found at {BIN} (set MYOLATTICE_BIN)")
    subprocess.run(
        [str(BIN), "curves", "-o", str(out), *extra],
        check=True,
        timeout=60,
        capture_output=True,
    )


def read_csv(path: Path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


@pytest.fixture(scope="module", params=sorted(CASES))
def curves(request, tmp_path_factory):
    extra, e0, scale = CASES[request.param]
    out = tmp_path_factory.mktemp(f"curves-{request.param}")
    run_curves(out, extra + ["--no-plots"])
    return {
        "name": request.param,
        "e0": e0,
        "scale": scale,
        "fl": read_csv(out / "force_length.csv"),
        "fv": read_csv(out / "force_velocity.csv"),
        "act": read_csv(out / "activation.csv"),
    }


def close(a, b, tol=TOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    err = np.abs(a - b) / np.maximum(1.0, np.abs(b))
    return float(err.max()), int(err.argmax())


# --------------------------------------------------------------------------- OpenSim


@pytest.fixture(scope="module")
def osim():
    return pytest.importorskip("opensim")


def make_muscle(osim, e0, scale):
    m = osim.DeGrooteFregly2016Muscle()
    m.set_passive_fiber_strain_at_one_norm_force(e0)
    m.set_active_force_width_scale(scale)
    return m


def test_opensim_version(osim):
    assert osim.__version__.startswith("4."), osim.__version__


def test_force_length_matches_opensim(osim, curves):
    m = make_muscle(osim, curves["e0"], curves["scale"])
    fl = curves["fl"]
    l = fl["l_norm"]
    assert len(l) >= 100
    ref = {
        "f_al": [m.calcActiveForceLengthMultiplier(x) for x in l],
        "df_al": [m.calcActiveForceLengthMultiplierDerivative(x) for x in l],
        "f_pe": [m.calcPassiveForceMultiplier(x) for x in l],
        "df_pe": [m.calcPassiveForceMultiplierDerivative(x) for x in l],
        "int_f_pe": [m.calcPassiveForceMultiplierIntegral(x) for x in l],
    }
    for col, want in ref.items():
        err, i = close(fl[col], want)
        assert err < TOL, f"{curves['name']}: {col} differs by {err:.3e} at l={l[i]}"


def test_force_velocity_matches_opensim(osim, curves):
    M = osim.DeGrooteFregly2016Muscle
    fv = curves["fv"]
    v = fv["v_norm"]
    want = [M.calcForceVelocityMultiplier(x) for x in v]
    err, i = close(fv["f_v"], want)
    assert err < TOL, f"f_v differs by {err:.3e} at v={v[i]}"
    # inverse curve at the written multipliers: OpenSim's inverse of our f_v
    inv = [M.calcForceVelocityInverseCurve(f) for f in fv["f_v"]]
    err, i = close(fv["v_inverse"], inv)
    assert err < TOL, f"v_inverse differs by {err:.3e} at v={v[i]}"
    # OpenSim has no f_V derivative: central differences of OpenSim's f_V
    h = 1e-6
    fd = [(M.calcForceVelocityMultiplier(x + h) - M.calcForceVelocityMultiplier(x - h)) / (2 * h) for x in v]
    err, i = close(fv["df_v"], fd)
    assert err < 1e-8, f"df_v differs from OpenSim finite differences by {err:.3e} at v={v[i]}"


def test_fibre_damping_default_documented(osim):
    # HillParameters documents that OpenSim 4.6's default fiber_damping is 0
    # (myolattice defaults to 0.01): keep that statement true.
    m = osim.DeGrooteFregly2016Muscle()
    assert m.get_fiber_damping() == 0.0
    assert m.get_activation_time_constant() == 0.015
    assert m.get_deactivation_time_constant() == 0.060
    assert m.get_max_contraction_velocity() == 10.0
    assert m.get_passive_fiber_strain_at_one_norm_force() == 0.6


class OpenSimActivation:
    """OpenSim's activation derivative, read from a one-muscle model."""

    def __init__(self, osim):
        self.osim = osim
        self.models = {}

    def _model(self, e):
        if e not in self.models:
            osim = self.osim
            model = osim.Model()
            body = osim.Body("b", 1.0, osim.Vec3(0), osim.Inertia(1))
            model.addBody(body)
            model.addJoint(osim.SliderJoint("j", model.getGround(), body))
            m = osim.DeGrooteFregly2016Muscle()
            m.setName("m")
            m.set_ignore_tendon_compliance(True)
            m.set_max_isometric_force(100.0)
            m.set_optimal_fiber_length(0.1)
            m.set_tendon_slack_length(0.05)
            m.addNewPathPoint("o", model.getGround(), osim.Vec3(0))
            m.addNewPathPoint("i", body, osim.Vec3(0.15, 0, 0))
            model.addForce(m)
            ctrl = osim.PrescribedController()
            ctrl.addActuator(m)
            ctrl.prescribeControlForActuator("m", osim.Constant(float(e)))
            model.addController(ctrl)
            state = model.initSystem()
            self.models[e] = (model, m, state)
        return self.models[e]

    def derivative(self, a, e):
        model, m, s = self._model(float(e))
        m.setActivation(s, float(a))
        model.realizeAcceleration(s)
        assert m.getControl(s) == pytest.approx(e, abs=0.0)
        return m.getStateVariableDerivativeValue(s, "activation")


def test_activation_derivative_matches_opensim(osim, curves):
    if curves["name"] != "default":
        pytest.skip("not applicable: OpenSim caches the time constants in static variables; defaults only")
    act = curves["act"]
    ref = OpenSimActivation(osim)
    idx = np.unique(np.linspace(0, len(act["t"]) - 1, 120).astype(int))
    want = [ref.derivative(act["activation"][i], act["excitation"][i]) for i in idx]
    err, j = close(act["da_dt"][idx], want)
    assert err < TOL, f"da/dt differs by {err:.3e} at t={act['t'][idx[j]]}"


# ------------------------------------------------- independent formulas (numpy/scipy only)


def gauss(x, b1, b2, b3, b4):
    return b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2)


def f_al(l, scale=1.0):
    x = (np.asarray(l) - 1.0) / scale + 1.0
    return sum(gauss(x, *b) for b in B)


def f_v(v):
    t = D2 * np.asarray(v) + D3
    return D1 * np.arcsinh(t) + D4  # ln(t + sqrt(t^2+1)) == asinh(t)


def f_pe(l, e0=0.6):
    off = math.exp(KPE * (LMIN - 1.0) / e0)
    return (np.exp(KPE * (np.asarray(l) - 1.0) / e0) - off) / (math.exp(KPE) - off)


def adot(a, e, ta=0.015, td=0.060, b=0.1):
    z = 0.5 + 1.5 * a
    f = 0.5 * np.tanh(b * (e - a))
    return ((f + 0.5) / (ta * z) + z * (0.5 - f) / td) * (e - a)


def test_published_reference_values():
    assert abs(f_al(0.7) - 0.684233276772) < TOL
    assert abs(f_v(-0.5) - 0.234036393549) < TOL
    assert abs(f_pe(1.5) - 0.513374088169) < TOL


def test_curves_match_independent_formulas(curves):
    from scipy.integrate import quad

    fl, fv = curves["fl"], curves["fv"]
    l, v = fl["l_norm"], fv["v_norm"]
    e0, s = curves["e0"], curves["scale"]
    for col, want in (("f_al", f_al(l, s)), ("f_pe", f_pe(l, e0))):
        err, i = close(fl[col], want)
        assert err < TOL, f"{col} differs by {err:.3e} at l={l[i]}"
    err, i = close(fv["f_v"], f_v(v))
    assert err < TOL, f"f_v differs by {err:.3e} at v={v[i]}"
    # integral of f_pe by adaptive quadrature
    for i in range(0, len(l), 20):
        want, _ = quad(lambda x: f_pe(x, e0), LMIN, l[i], epsabs=1e-13, epsrel=1e-13)
        assert abs(fl["int_f_pe"][i] - want) < 1e-10 * max(1.0, abs(want)), l[i]
    # the inverse round-trips back to v
    err, i = close(fv["v_inverse"], v)
    assert err < 1e-12, f"inverse round trip {err:.3e} at v={v[i]}"
    # key points of the default curves
    if curves["name"] == "default":
        assert l[0] == 0.2 and l[-1] == 1.8 and v[0] == -1.0 and v[-1] == 1.0
        assert fl["f_pe"][0] == pytest.approx(0.0, abs=1e-15)
        assert fv["f_v"][0] == pytest.approx(0.0, abs=1e-12)
        assert float(f_v(0.0)) == pytest.approx(1.0, abs=1e-12)


def scipy_trace(t, e, a0):
    """Step-by-step DOP853 integration of the ODE, zero-order-hold excitation."""
    from scipy.integrate import solve_ivp

    ref = [a0]
    for k in range(len(t) - 1):
        sol = solve_ivp(
            lambda _t, y, ek=e[k]: adot(y, ek),
            (t[k], t[k + 1]),
            [ref[-1]],
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        ref.append(sol.y[0, -1])
    return np.array(ref)


def test_activation_trace_matches_scipy(curves, tmp_path):
    if curves["name"] != "default":
        pytest.skip("not applicable: activation uses the default dynamics in both cases")
    act = curves["act"]
    t, e, a = act["t"], act["excitation"], act["activation"]
    assert np.all((a >= 0.01) & (a <= 1.0)), "activation leaves [min_activation, 1]"
    assert np.all(np.isfinite(act["da_dt"]))
    # the written derivative is the ODE's right-hand side
    err, i = close(act["da_dt"], adot(a, e))
    assert err < TOL, f"da_dt differs from the formula by {err:.3e} at t={t[i]}"
    worst = float(np.abs(a - scipy_trace(t, e, a[0])).max())
    # one RK4 step per 1 ms: documented <= 2.8e-6 per step (measured 3.0e-6 here)
    assert worst < 1e-5, f"activation trace deviates from scipy by {worst:.3e}"
    # halving the sub-step converges towards scipy (RK4: ~16x per halving)
    run_curves(tmp_path, ["--no-plots", "--max-substep", "0.0005"])
    fine = read_csv(tmp_path / "activation.csv")
    assert np.array_equal(fine["excitation"], e)
    worst_fine = float(np.abs(fine["activation"] - scipy_trace(t, e, a[0])).max())
    assert worst_fine < 5e-7 and worst_fine < worst / 5, (worst, worst_fine)
    # rises while excited, falls after, and relaxes to the floor
    on = (t > 0.0105) & (t < 0.2)
    assert np.all(np.diff(a[on]) > 0)
    off = t > 0.2005
    assert np.all(np.diff(a[off]) <= 0)
    assert a[-1] == pytest.approx(0.01, abs=1e-4)
