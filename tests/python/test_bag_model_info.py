"""A `simulate --bag` bag describes itself: one `/model_info` message at its start.

The bag is read with `rosbags` (AnyReader, types from the repo's msg/ files), the
`myolattice/msg/ModelInfo` message is decoded with them, and every field is
checked against the model file read here in Python (PyYAML-free: ruamel.yaml),
not against the library:
* sizes, degrees, knot vectors, aponeuroses and name straight from the YAML;
* one fibre per (v, w) control-point column (the mechanics seeds a fibre at each
  lattice column), all in the default config's single group named after the
  model's `region`;
* the rest volume V = ∫ det J du dv dw, integrated here with scipy's B-spline
  basis and Gauss–Legendre (ceil(3p/2) points per knot span is exact for a
  polynomial solid, REFERENCE.md "Numerics");
* dt / state rate from the mechanics config passed on the command line.
rosbags re-serialises the decoded message to the very bytes in the bag, so the
CDR layout is the .msg definition's.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import BIN, ROOT, require_binary

MODELS = [
    (None, ROOT / "models" / "soleus.yaml", "bundled:soleus"),
    (ROOT / "models" / "soleus_anterior.yaml", ROOT / "models" / "soleus_anterior.yaml", None),
]


def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for f in sorted((ROOT / "msg").glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"myolattice/msg/{f.stem}"))
    store.register(types)
    return store


def load_yaml(path: Path):
    from ruamel.yaml import YAML

    return YAML(typ="safe").load(path.read_text())


def gauss_rule(knots: np.ndarray, degree: int):
    """Gauss–Legendre points and weights over every non-empty knot span."""
    n = math.ceil(3 * degree / 2)
    x, w = np.polynomial.legendre.leggauss(n)
    xs, ws = [], []
    for a, b in zip(knots[:-1], knots[1:]):
        if b > a:
            xs.append(0.5 * (a + b) + 0.5 * (b - a) * x)
            ws.append(0.5 * (b - a) * w)
    return np.concatenate(xs), np.concatenate(ws)


def basis(knots: np.ndarray, degree: int, count: int, x: np.ndarray):
    """Values and first derivatives of every basis function at x: (len(x), count) each."""
    from scipy.interpolate import BSpline

    spl = BSpline(knots, np.eye(count), degree, extrapolate=False)
    return spl(x), spl.derivative()(x)


def rest_volume(model) -> float:
    """V = ∫ |det J| over the parameter cube, with scipy's B-spline basis."""
    nu, nv, nw = model["size"]
    p = np.asarray(model["control_points"], dtype=float).reshape(nw, nv, nu, 3)
    rules, bases = [], []
    for axis, key in enumerate("uvw"):
        t = np.asarray(model["knots"][key], dtype=float)
        x, w = gauss_rule(t, model["degrees"][axis])
        rules.append(w)
        bases.append(basis(t, model["degrees"][axis], model["size"][axis], x))
    (bu, du), (bv, dv), (bw, dw) = bases
    xu = np.einsum("ai,bj,ck,kjid->abcd", du, bv, bw, p)
    xv = np.einsum("ai,bj,ck,kjid->abcd", bu, dv, bw, p)
    xw = np.einsum("ai,bj,ck,kjid->abcd", bu, bv, dw, p)
    det = np.einsum("abcd,abcd->abc", xu, np.cross(xv, xw))
    weights = np.einsum("a,b,c->abc", *rules)
    return float(abs(np.sum(weights * det)))


def simulate_bag(tmp_path: Path, model_arg: Path | None, dt: float) -> Path:
    cfg = tmp_path / "mechanics.yaml"
    cfg.write_text(f"dt: {dt!r}\n")
    bag = tmp_path / "bag"
    args = [str(require_binary()), "simulate"]
    if model_arg is not None:
        args.append(str(model_arg))
    args += ["--duration", "0.004", "--constant", "0.3", "--config", str(cfg),
             "-o", str(tmp_path / "out"), "--lattice-every", "0", "--bag", str(bag)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return bag


@pytest.mark.parametrize("model_arg,model_file,source", MODELS, ids=["bundled", "file"])
def test_simulated_bag_holds_one_model_info_matching_the_model_file(tmp_path, model_arg, model_file, source):
    from rosbags.highlevel import AnyReader

    dt = 0.002
    bag = simulate_bag(tmp_path, model_arg, dt)
    model = load_yaml(model_file)
    store = typestore()
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic == "/model_info"]
        assert len(conns) == 1 and conns[0].msgtype == "myolattice/msg/ModelInfo"
        infos = [(t, raw, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]
        states = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                  reader.messages(connections=[c for c in reader.connections if c.topic == "/muscle_state"])]
        first_log_time = min(t for _, t, _ in reader.messages())
    assert len(infos) == 1, f"{len(infos)} model_info messages"
    log_time, raw, m = infos[0]
    # written first, at the bag's start, stamped like the state topics
    assert log_time == first_log_time == 0
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (0, 0, "muscle")
    # the CDR bytes are exactly what rosbags makes of the decoded message
    assert bytes(store.serialize_cdr(m, "myolattice/msg/ModelInfo")) == bytes(raw)

    nu, nv, nw = model["size"]
    assert m.name == model["name"]
    assert m.format_version == str(model["version"])
    assert m.source == (source if source is not None else str(model_arg))
    assert list(m.sizes) == [nu, nv, nw]
    assert nu * nv * nw == len(model["control_points"])
    assert list(m.degrees) == list(model["degrees"])
    for key in "uvw":
        assert list(getattr(m, f"knots_{key}")) == [float(k) for k in model["knots"][key]], key
    assert list(m.aponeuroses) == list(model["aponeuroses"])
    # one fibre per (v, w) column, every one in the default config's one group (the region)
    assert list(m.group_names) == [model["region"]]
    assert len(m.fibre_group) == nv * nw
    assert set(m.fibre_group) == {0}
    v0 = rest_volume(model)
    assert math.isclose(m.rest_volume, v0, rel_tol=1e-9), (m.rest_volume, v0)
    assert all(math.isclose(s.rest_volume, m.rest_volume, rel_tol=0, abs_tol=0) for s in states)
    # no independent reference for the rest muscle–tendon length here: positive and within the lattice
    pts = np.asarray(model["control_points"], dtype=float)
    assert 0 < m.rest_muscle_tendon_length < np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))
    assert m.dt == dt
    assert m.state_rate == 1 / dt  # every step is recorded
    assert m.marker_rate == 0.0  # a bag has no markers
    assert len(states) == round(0.004 / dt)


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
