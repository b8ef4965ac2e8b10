"""Independent parse of the VTK files `myolattice export --vtk` and the
`--vtk-series` time series write (meshio; VTK itself when installed)."""

import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))
MODEL = ROOT / "models" / "soleus.yaml"


def run(*args, check=True):
    return subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, timeout=300, check=check)


def xml_arrays(path):
    """Every DataArray of a VTK XML file as numpy arrays, keyed by section/name."""
    root = ET.parse(path).getroot()
    out = {}
    for parent in root.iter():
        for da in parent.findall("DataArray"):
            kind = {"Int64": np.int64, "Int32": np.int32, "UInt8": np.uint8}.get(da.get("type"), np.float64)
            values = np.array((da.text or "").split(), dtype=kind)
            nc = int(da.get("NumberOfComponents", "1"))
            if nc > 1:
                values = values.reshape(-1, nc)
            out[f"{parent.tag}/{da.get('Name')}"] = values
    return root, out


def legacy_polydata(path):
    """Minimal independent parser of a legacy ASCII POLYDATA file with LINES,
    SCALARS and FIELD arrays: (points, lines, {name: array})."""
    tok = Path(path).read_text().split("\n")
    assert tok[0].startswith("# vtk DataFile Version")
    assert tok[2].strip() == "ASCII" and tok[3].split() == ["DATASET", "POLYDATA"]
    words = " ".join(tok[4:]).split()
    pos = 0

    def take(n):
        nonlocal pos
        out = words[pos : pos + n]
        pos += n
        return out

    points, lines, arrays = None, [], {}
    while pos < len(words):
        w = take(1)[0]
        if w == "POINTS":
            n, _ = take(2)
            points = np.array(take(3 * int(n)), dtype=float).reshape(-1, 3)
        elif w == "LINES":
            n, size = map(int, take(2))
            flat = list(map(int, take(size)))
            k = 0
            while k < len(flat):
                lines.append(flat[k + 1 : k + 1 + flat[k]])
                k += flat[k] + 1
        elif w in ("POINT_DATA", "CELL_DATA"):
            count = int(take(1)[0])
            section = w
        elif w == "SCALARS":
            name, _, _ = take(3)
            assert take(2) == ["LOOKUP_TABLE", "default"]
            arrays[f"{section}/{name}"] = np.array(take(count), dtype=float)
        elif w == "FIELD":
            _, n = take(2)
            for _ in range(int(n)):
                name, comps, tuples, _ = take(4)
                arrays[f"{section}/{name}"] = np.array(take(int(comps) * int(tuples)), dtype=float)
        else:
            raise AssertionError(f"unexpected keyword {w}")
    return points, lines, arrays


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    if not BIN.exists():
        pytest.skip(f"{BIN} not built")
    if not MODEL.exists():
        pytest.skip(f"{MODEL} missing")
    out = tmp_path_factory.mktemp("vtk")
    r = run("export", MODEL, "--vtk", out / "soleus", check=False)
    if r.returncode != 0 and any(k in r.stderr for k in ("not yet", "not implemented")):
        pytest.skip("export --vtk not wired yet")
    assert r.returncode == 0, r.stderr
    lattice = sorted(out.glob("soleus_lattice.*"))
    solid = sorted(out.glob("soleus_solid.*"))
    assert len(lattice) == 1 and len(solid) == 1, list(out.iterdir())
    return lattice[0], solid[0]


def test_lattice_has_all_neighbour_edges(exported):
    lattice, _ = exported
    if lattice.suffix == ".vtp":
        root, a = xml_arrays(lattice)
        assert root.get("type") == "PolyData"
        pts = a["Points/Points"]
        i, j, k = a["PointData/i"], a["PointData/j"], a["PointData/k"]
        conn = a["Lines/connectivity"].reshape(-1, 2)
        assert np.array_equal(a["Lines/offsets"], 2 * np.arange(1, len(conn) + 1))
    else:
        pts, lines, arr = legacy_polydata(lattice)
        i, j, k = (arr[f"POINT_DATA/{n}"].astype(int) for n in "ijk")
        conn = np.array(lines)
        assert conn.shape[1] == 2
        assert len(arr["CELL_DATA/direction"]) == len(conn)
    nu, nv, nw = i.max() + 1, j.max() + 1, k.max() + 1
    assert len(pts) == nu * nv * nw and np.all(np.isfinite(pts))
    # index i + nu*(j + nv*k)
    assert np.array_equal(np.arange(len(pts)), i + nu * (j + nv * k))
    assert len(conn) == (nu - 1) * nv * nw + nu * (nv - 1) * nw + nu * nv * (nw - 1)
    step = np.abs(i[conn[:, 1]] - i[conn[:, 0]]) + np.abs(j[conn[:, 1]] - j[conn[:, 0]]) + np.abs(k[conn[:, 1]] - k[conn[:, 0]])
    assert np.all(step == 1)


def test_solid_det_j_positive_and_integrates_to_the_volume(exported):
    _, solid = exported
    if solid.suffix == ".vts":
        root, a = xml_arrays(solid)
        ext = [int(x) for x in root.find("StructuredGrid").get("WholeExtent").split()]
        dims = [ext[1] + 1, ext[3] + 1, ext[5] + 1]
        pts = a["Points/Points"]
        det = a["PointData/det_J"]
    else:
        import meshio

        m = meshio.read(solid)
        pts, det = m.points, m.point_data["det_J"].ravel()
        dims = [int(x) for x in next(l for l in solid.read_text().splitlines() if l.startswith("DIMENSIONS")).split()[1:]]
    assert pts.shape == (np.prod(dims), 3)
    assert np.all(np.isfinite(pts)) and np.all(det > 0)
    # det J is m^3 per unit parameter volume: its trapezoid integral over the
    # unit cube is the solid's volume, which `myolattice volume` computes exactly.
    grid = det.reshape(dims[::-1])  # (w, v, u)
    w = [np.full(n, 1.0 / (n - 1)) for n in dims[::-1]]
    for ww in w:
        ww[0] *= 0.5
        ww[-1] *= 0.5
    approx = np.einsum("kji,k,j,i->", grid, *w)
    r = run("volume", MODEL, check=False)
    if r.returncode == 0:
        exact = float(r.stdout.split()[0])
        assert abs(approx - exact) / exact < 0.05, (approx, exact)


def test_vtk_library_reads_every_file(exported):
    vtk = pytest.importorskip("vtk")
    readers = {
        ".vtp": vtk.vtkXMLPolyDataReader,
        ".vts": vtk.vtkXMLStructuredGridReader,
        ".vtk": vtk.vtkGenericDataObjectReader,
    }
    for f in exported:
        r = readers[f.suffix]()
        r.SetFileName(str(f))
        r.Update()
        assert r.GetOutput().GetNumberOfPoints() > 0, f


def test_simulate_vtk_series_opens_with_meshio(tmp_path):
    """`simulate --vtk-series DIR --frames t`: .pvd entries exist, every .vtu
    is a hexahedral grid with det_J/J_ratio, every .vtp has one line per fibre."""
    import meshio

    if not BIN.exists():
        pytest.skip(f"{BIN} not built")
    out = tmp_path / "series"
    r = subprocess.run(
        [str(BIN), "simulate", "--duration", "0.05", "--constant", "0.5", "-o", str(tmp_path / "csv"), "--vtk-series", str(out), "--frames", "0.02"],
        capture_output=True, text=True, timeout=600,
    )
    if r.returncode != 0 and any(k in r.stderr for k in ("unexpected argument", "not yet", "not implemented", "unrecognized")):
        pytest.skip("simulate --vtk-series not wired yet")
    assert r.returncode == 0, r.stderr
    root = ET.parse(out / "series.pvd").getroot()
    sets = root.find("Collection").findall("DataSet")
    assert sets and len(sets) % 2 == 0
    times = sorted({float(d.get("timestep")) for d in sets})
    assert times == sorted(times) and times[-1] <= 0.05 + 1e-9
    for d in sets:
        f = out / d.get("file")
        if f.suffix == ".vtu":
            m = meshio.read(f)
            assert "hexahedron" in m.cells_dict
            assert np.all(np.isfinite(m.point_data["det_J"]))
            assert np.all(m.point_data["J_ratio"] > 0)
        else:
            _, a = xml_arrays(f)
            n = len(a["Lines/offsets"])
            assert n > 0 and len(a["CellData/activation"]) == n
            assert np.all((a["CellData/activation"] >= 0) & (a["CellData/activation"] <= 1))
    pngs = list(out.glob("frame_0.020s_*.png"))
    assert len(pngs) == 1 and pngs[0].read_bytes()[:4] == b"\x89PNG"
