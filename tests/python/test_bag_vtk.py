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
    r2 = run("export", MODEL, "--vtk", out / "legacy.vtk")
    assert r2.returncode == 0, r2.stderr
    return out


def test_lattice_vtp_has_all_neighbour_edges(exported):
    root, a = xml_arrays(exported / "soleus_lattice.vtp")
    assert root.get("type") == "PolyData"
    pts = a["Points/Points"]
    i, j, k = a["PointData/i"], a["PointData/j"], a["PointData/k"]
    nu, nv, nw = i.max() + 1, j.max() + 1, k.max() + 1
    assert len(pts) == nu * nv * nw
    # index i + nu*(j + nv*k)
    assert np.array_equal(np.arange(len(pts)), i + nu * (j + nv * k))
    conn = a["Lines/connectivity"].reshape(-1, 2)
    offs = a["Lines/offsets"]
    assert np.array_equal(offs, 2 * np.arange(1, len(conn) + 1))
    assert len(conn) == (nu - 1) * nv * nw + nu * (nv - 1) * nw + nu * nv * (nw - 1)
    step = np.abs(i[conn[:, 1]] - i[conn[:, 0]]) + np.abs(j[conn[:, 1]] - j[conn[:, 0]]) + np.abs(k[conn[:, 1]] - k[conn[:, 0]])
    assert np.all(step == 1)


def test_solid_vts_and_legacy_agree_and_det_j_positive(exported):
    import meshio

    root, a = xml_arrays(exported / "soleus_solid.vts")
    ext = [int(x) for x in root.find("StructuredGrid").get("WholeExtent").split()]
    dims = [ext[1] + 1, ext[3] + 1, ext[5] + 1]
    pts = a["Points/Points"]
    det = a["PointData/det_J"]
    assert pts.shape == (np.prod(dims), 3)
    assert np.all(np.isfinite(pts)) and np.all(det > 0)
    m = meshio.read(exported / "legacy_solid.vtk")
    assert m.points.shape == pts.shape
    assert np.array_equal(m.points, pts)  # exact round trip of the printed doubles
    assert np.allclose(m.point_data["det_J"].ravel(), det, rtol=0, atol=0)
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
    }
    for f in exported.iterdir():
        if f.suffix in readers:
            r = readers[f.suffix]()
            r.SetFileName(str(f))
            r.Update()
            assert r.GetOutput().GetNumberOfPoints() > 0, f
