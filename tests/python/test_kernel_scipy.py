"""Independent cross-check of the B-spline kernel (issue 2) against scipy.

`myolattice eval` and `myolattice volume` on the bundled soleus are compared with a
tensor-product evaluation built from scipy.interpolate.BSpline basis functions and a
scipy-side Gauss-Legendre integral of det J.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

scipy_interp = pytest.importorskip("scipy.interpolate")
yaml = pytest.importorskip("yaml")

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))


def load_model(path: Path):
    m = yaml.safe_load(path.read_text())
    deg = m["degrees"]
    size = m["size"]
    knots = [np.array(m["knots"][a], dtype=float) for a in "uvw"]
    q = np.array(m["control_points"], dtype=float).reshape(size[2], size[1], size[0], 3)  # [k][j][i]
    return deg, size, knots, q


def basis(knots, deg, n, t, nu=0):
    """Values (or derivatives) of all n basis functions at parameters t, shape (len(t), n)."""
    out = np.zeros((len(t), n))
    for i in range(n):
        c = np.zeros(n)
        c[i] = 1.0
        b = scipy_interp.BSpline(knots, c, deg, extrapolate=False)
        vals = b(t, nu=nu) if nu else b(t)
        out[:, i] = np.nan_to_num(vals)
    # scipy leaves t = 1 outside the last half-open interval: evaluate just inside
    last = t >= knots[-1]
    if last.any():
        out[last] = basis(knots, deg, n, np.full(last.sum(), knots[-1] - 1e-13), nu)
    return out


def evaluate(model, u, v, w):
    deg, size, knots, q = model
    bu, bv, bw = (basis(knots[a], deg[a], size[a], x) for a, x in enumerate((u, v, w)))
    du, dv, dw = (basis(knots[a], deg[a], size[a], x, nu=1) for a, x in enumerate((u, v, w)))
    x = np.einsum("pi,pj,pk,kjic->pc", bu, bv, bw, q)
    ju = np.einsum("pi,pj,pk,kjic->pc", du, bv, bw, q)
    jv = np.einsum("pi,pj,pk,kjic->pc", bu, dv, bw, q)
    jw = np.einsum("pi,pj,pk,kjic->pc", bu, bv, dw, q)
    return x, np.stack([ju, jv, jw], axis=2)  # J[:, r, c] = d x_r / d param_c


def test_eval_matches_scipy(tmp_path):
    model_path = ROOT / "models" / "soleus.yaml"
    model = load_model(model_path)
    rng = np.random.default_rng(7)
    uvw = rng.random((200, 3))
    uvw[0] = [0, 0, 0]
    uvw[1] = [1, 1, 1]
    params = tmp_path / "uvw.csv"
    np.savetxt(params, uvw, delimiter=",", header="u,v,w", comments="", fmt="%.17g")
    out = subprocess.run([str(BIN), "eval", str(model_path), "--params", str(params)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    rows = np.loadtxt(out.stdout.splitlines()[1:], delimiter=",")
    x, jac = evaluate(model, uvw[:, 0], uvw[:, 1], uvw[:, 2])
    scale = np.abs(x).max()
    np.testing.assert_allclose(rows[:, 3:6], x, atol=1e-12 * scale, rtol=0)
    ours = rows[:, 6:15].reshape(-1, 3, 3)
    np.testing.assert_allclose(ours, jac, atol=1e-9 * np.abs(jac).max(), rtol=0)


def test_volume_matches_scipy_quadrature():
    model_path = ROOT / "models" / "soleus.yaml"
    deg, size, knots, q = model = load_model(model_path)
    # Gauss-Legendre per knot span, 6 points (> ceil(3p/2) = 5 needed for exactness)
    gx, gw = np.polynomial.legendre.leggauss(6)
    nodes, weights = [], []
    for a in range(3):
        br = np.unique(knots[a])
        t = np.concatenate([(br[s] + br[s + 1]) / 2 + (br[s + 1] - br[s]) / 2 * gx for s in range(len(br) - 1)])
        wt = np.concatenate([(br[s + 1] - br[s]) / 2 * gw for s in range(len(br) - 1)])
        nodes.append(t)
        weights.append(wt)
    U, V, W = np.meshgrid(*nodes, indexing="ij")
    WU, WV, WW = np.meshgrid(*weights, indexing="ij")
    _, jac = evaluate(model, U.ravel(), V.ravel(), W.ravel())
    vol = float(np.sum(np.linalg.det(jac) * (WU * WV * WW).ravel()))
    out = subprocess.run([str(BIN), "volume", str(model_path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    ours = float(out.stdout.strip())
    assert abs(ours - vol) < 1e-12 * abs(vol), (ours, vol)
