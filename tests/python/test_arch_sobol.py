"""Fibre seeds and fibre measures against independent implementations.

* `myolattice measure` seeds fibres at points 1..=N of the unscrambled 2-D Sobol
  sequence (Joe-Kuo direction numbers): they must equal scipy's
  `qmc.Sobol(d=2, scramble=False).random(N + 1)[1:]` exactly.
* The measured fibre lengths and pennation angles must agree with an
  independent evaluation of the same model file: scipy.interpolate.BSpline
  basis functions, scipy.integrate.quad for the arc length, and the angle
  between the u-tangent and the plane of the v- and w-tangents at each end.
"""

import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import BSpline
from scipy.stats import qmc

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))


def run(*args):
    out = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def read_fibres(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.filterwarnings("ignore:The balance properties")
def test_seeds_equal_scipy_unscrambled_sobol(tmp_path):
    n = 200
    run("measure", "--fibres", n, "--no-plots", "-o", tmp_path)
    rows = read_fibres(tmp_path / "fibres.csv")
    assert len(rows) == n
    got = np.array([[float(r["v"]), float(r["w"])] for r in rows])
    expected = qmc.Sobol(d=2, scramble=False).random(n + 1)[1:]
    # dyadic rationals with few digits: printed with 12 decimals, they are exact
    assert np.array_equal(got, expected)
    assert np.all((got > 0) & (got < 1))


class Solid:
    """Independent tensor-product B-spline solid from a model JSON file."""

    def __init__(self, model):
        self.deg = model["degrees"]
        self.size = model["size"]
        knots = model["knots"]
        self.t = [np.array(knots[a]) for a in "uvw"]
        nu, nv, nw = self.size
        self.c = np.array(model["control_points"]).reshape(nw, nv, nu, 3)
        self.basis = [BSpline(self.t[a], np.eye(self.size[a]), self.deg[a]) for a in range(3)]
        self.dbasis = [b.derivative() for b in self.basis]

    def jac(self, u, v, w):
        b = [self.basis[a]([u, v, w][a]) for a in range(3)]
        d = [self.dbasis[a]([u, v, w][a]) for a in range(3)]
        du = np.einsum("i,j,k,kjic->c", d[0], b[1], b[2], self.c)
        dv = np.einsum("i,j,k,kjic->c", b[0], d[1], b[2], self.c)
        dw = np.einsum("i,j,k,kjic->c", b[0], b[1], d[2], self.c)
        return du, dv, dw

    def length(self, v, w):
        inner = sorted(set(self.t[0][1:-1]) - {0.0, 1.0})
        val, _ = quad(lambda u: np.linalg.norm(self.jac(u, v, w)[0]), 0.0, 1.0,
                      points=inner or None, epsabs=0.0, epsrel=1e-12, limit=200)
        return val

    def pennation(self, v, w, u):
        du, dv, dw = self.jac(u, v, w)
        n = np.cross(dv, dw)
        s = abs(du @ n) / (np.linalg.norm(du) * np.linalg.norm(n))
        return np.degrees(np.arcsin(min(s, 1.0)))


def test_measures_match_independent_bspline_evaluation(tmp_path):
    model = tmp_path / "posterior.json"
    run("fit", ROOT / "data" / "soleus_posterior_fibres.csv", "--lattice", "6x6x10", "--degree", 3, "-o", model)
    run("measure", model, "--fibres", 40, "--no-plots", "-o", tmp_path / "m")
    solid = Solid(json.loads(model.read_text()))
    rows = read_fibres(tmp_path / "m" / "fibres.csv")
    assert len(rows) == 40
    for r in rows:
        v, w = float(r["v"]), float(r["w"])
        length = solid.length(v, w)
        assert float(r["length_m"]) == pytest.approx(length, rel=1e-8)
        assert float(r["pennation_start_deg"]) == pytest.approx(solid.pennation(v, w, 0.0), abs=1e-6)
        assert float(r["pennation_end_deg"]) == pytest.approx(solid.pennation(v, w, 1.0), abs=1e-6)
    summary = json.loads((tmp_path / "m" / "summary.json").read_text())
    lengths = np.array([float(r["length_m"]) for r in rows])
    st = summary["regions"]["posterior"]["fibre_length_m"]
    assert st["mean"] == pytest.approx(lengths.mean(), rel=1e-9)
    assert st["sd"] == pytest.approx(lengths.std(ddof=1), rel=1e-6)
    assert st["min"] == pytest.approx(lengths.min(), rel=1e-9)
    assert st["max"] == pytest.approx(lengths.max(), rel=1e-9)
