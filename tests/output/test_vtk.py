"""VTK output (ngslimb.output.vtk): .vtu files ParaView reads, a .pvd index, vertex fields of a solve."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.output.vtk import (
    lagrange_nodes,
    mesh_arrays,
    read_pvd,
    solution_fields,
    write_pvd,
    write_solution_vtu,
    write_vtu,
)


@pytest.fixture
def meshio():
    """A real reader of ParaView files (the test extra)."""
    return pytest.importorskip("meshio")


_DTYPES = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "Int32": "<i4", "UInt8": "u1"}


def _decode_binary(text, dtype, root):
    """A base64 ``DataArray`` of a VTK XML file: a UInt64 header [blocks, block size, last
    block size, compressed sizes...] and the zlib-compressed blocks, each base64-encoded."""
    import base64
    import zlib

    assert root.get("header_type") == "UInt64" and root.get("compressor") == "vtkZLibDataCompressor"
    text = "".join(text.split())
    nblocks = int(np.frombuffer(base64.b64decode(text[:32]), "<u8")[0])
    head_len = 4 * -(-(3 + nblocks) * 8 // 3)  # base64 length of the whole header
    sizes = np.frombuffer(base64.b64decode(text[:head_len]), "<u8")[3:]
    data = base64.b64decode(text[head_len:])
    raw, at = b"", 0
    for size in sizes:
        raw += zlib.decompress(data[at: at + int(size)])
        at += int(size)
    return np.frombuffer(raw, dtype)


def read_vtu(path):
    """(piece attributes, {name: array (n, ncomp) or (n,)}, field data) of a .vtu, its arrays
    ASCII or zlib-compressed binary."""
    root = ET.parse(path).getroot()
    assert root.get("type") == "UnstructuredGrid"
    grid = root.find("UnstructuredGrid")
    piece = grid.find("Piece")

    def arrays(parent):
        out = {}
        for da in parent.findall("DataArray"):
            fmt = da.get("format")
            if fmt == "ascii":
                a = np.array(da.text.split(), dtype=float)
            else:
                assert fmt == "binary", fmt
                a = _decode_binary(da.text, _DTYPES[da.get("type")], root).astype(float)
            k = int(da.get("NumberOfComponents", "1"))
            out[da.get("Name")] = a.reshape(-1, k) if k > 1 else a
        return out

    fields = {"Points": arrays(piece.find("Points"))["Points"]}
    fields.update(arrays(piece.find("Cells")))
    fields.update(arrays(piece.find("PointData")))
    fd = grid.find("FieldData")
    return piece.attrib, fields, ({} if fd is None else arrays(fd))


@pytest.fixture(scope="module")
def solution():
    domain = nl.mesh_domain(nl.shapes.semicircle(M=16))
    return nl.StokesSolver(nl.Physics(mu=1, S=2, gamma=1)).solve(domain)


def test_write_vtu_two_triangles(tmp_path):
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    T = np.array([[0, 1, 2], [0, 2, 3]])
    v = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]])
    p = np.array([0.1, 0.2, 0.3, 1 / 3])
    write_vtu(tmp_path / "a.vtu", P, T, {"velocity": v, "pressure": p}, time=0.25)
    attrs, f, fd = read_vtu(tmp_path / "a.vtu")
    assert attrs == {"NumberOfPoints": "4", "NumberOfCells": "2"}
    np.testing.assert_array_equal(f["Points"], np.c_[P, np.zeros(4)])
    np.testing.assert_array_equal(f["connectivity"], T.ravel())
    np.testing.assert_array_equal(f["offsets"], [3, 6])
    np.testing.assert_array_equal(f["types"], [5, 5])  # VTK_TRIANGLE
    assert f["velocity"].shape == (4, 3)
    np.testing.assert_array_equal(f["velocity"], np.c_[v, np.zeros(4)])
    np.testing.assert_array_equal(f["pressure"], p)  # %.17g round-trips exactly
    np.testing.assert_array_equal(fd["time"], [0.25])
    pd = ET.parse(tmp_path / "a.vtu").getroot().find("UnstructuredGrid/Piece/PointData")
    assert pd.attrib == {"Scalars": "pressure", "Vectors": "velocity"}


def test_write_vtu_without_data_or_time(tmp_path):
    write_vtu(tmp_path / "b.vtu", np.zeros((3, 2)) + np.eye(3)[:, :2], [[0, 1, 2]])
    attrs, f, fd = read_vtu(tmp_path / "b.vtu")
    assert attrs["NumberOfPoints"] == "3" and attrs["NumberOfCells"] == "1" and fd == {}


def test_write_vtu_rejects_bad_input(tmp_path):
    P, T = np.zeros((3, 2)), np.array([[0, 1, 2]])
    with pytest.raises(ParameterError, match="outside"):
        write_vtu(tmp_path / "x.vtu", P, [[0, 1, 3]])
    with pytest.raises(ParameterError, match="points"):
        write_vtu(tmp_path / "x.vtu", np.zeros((3, 4)), T)
    with pytest.raises(ParameterError, match="'pressure'"):
        write_vtu(tmp_path / "x.vtu", P, T, {"pressure": np.zeros(4)})
    with pytest.raises(ParameterError, match="triangles"):
        write_vtu(tmp_path / "x.vtu", P, [[0.0, 1.0, 2.0]])


def test_write_pvd_lists_files_and_times(tmp_path):
    entries = [(0.0, "run_0000.vtu"), (0.005, "run_0001.vtu"), (0.5, tmp_path / "sub" / "run_0100.vtu")]
    write_pvd(tmp_path / "run.pvd", entries)
    root = ET.parse(tmp_path / "run.pvd").getroot()
    assert root.get("type") == "Collection"
    ds = root.findall("Collection/DataSet")
    assert [float(d.get("timestep")) for d in ds] == [0.0, 0.005, 0.5]
    # absolute paths are written relative to the .pvd's folder
    assert [d.get("file") for d in ds] == ["run_0000.vtu", "run_0001.vtu", "sub/run_0100.vtu"]


def test_semicircle_solution_fields_are_exact(solution, tmp_path):
    # SPEC §4.1: v = (S x / 2, S y / 2) lies in the velocity space, S = 2.
    P, T, fields = solution_fields(solution)
    domain = solution.domain
    assert P.shape == (domain.nv, 2) and T.shape == (domain.ntri, 3)
    write_vtu(tmp_path / "s.vtu", P, T, fields, time=0.0)
    attrs, f, fd = read_vtu(tmp_path / "s.vtu")
    assert attrs == {"NumberOfPoints": str(domain.nv), "NumberOfCells": str(domain.ntri)}
    x, y = f["Points"][:, 0], f["Points"][:, 1]
    S = 2.0
    np.testing.assert_allclose(f["velocity"], np.c_[S * x / 2, S * y / 2, 0 * x], rtol=0, atol=1e-10)
    # p = γ/R = 1 up to the spline-curvature error
    np.testing.assert_allclose(f["pressure"], 1.0, atol=1e-2)
    np.testing.assert_array_equal(f["connectivity"].reshape(-1, 3), T)
    np.testing.assert_array_equal(fd["time"], [0.0])


@pytest.mark.parametrize("element, order", [("mini", None), ("taylor-hood", 2)])
def test_vertex_values_equal_point_evaluation(element, order):
    # The first nv dofs of NGSolve's H1 space are the vertex values for any order
    # (P1 pressure for MINI and P2/P1, P2 pressure for P3/P2); n_axis = 8 keeps every
    # chord one mesh edge, which Taylor-Hood needs.
    domain = nl.mesh_domain(nl.shapes.semicircle(M=16), n_axis=8)
    sol = nl.StokesSolver(nl.Physics(mu=1, S=2, gamma=1), element=element, order=order).solve(domain)
    P, _, fields = solution_fields(sol)
    mesh = domain.mesh
    p_eval = np.array([sol.pressure(mesh(*pt)) for pt in P])
    v_eval = np.array([sol.velocity(mesh(*pt)) for pt in P])
    np.testing.assert_allclose(fields["pressure"], p_eval, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fields["velocity"], v_eval, rtol=0, atol=1e-12)


def test_mesh_arrays_accepts_domain_or_mesh(solution):
    P1, T1 = mesh_arrays(solution.domain)
    P2, T2 = mesh_arrays(solution.domain.mesh)
    np.testing.assert_array_equal(P1, P2)
    np.testing.assert_array_equal(T1, T2)
    assert T1.min() == 0 and T1.max() == len(P1) - 1


S = 2.0


@pytest.fixture(scope="module")
def semicircle():
    return nl.shapes.semicircle(M=16)


def _solve(b, element, order, geometry_order):
    dom = nl.mesh_domain(b, geometry_order=geometry_order, curve=b.curve("quintic") if geometry_order > 1 else None)
    return nl.StokesSolver(nl.Physics(1.0, S, 1.0), element, order).solve(dom)


def test_p1_file_is_binary_and_round_trips(tmp_path, semicircle, meshio):
    sol = _solve(semicircle, "mini", None, 1)
    path = write_solution_vtu(tmp_path / "p1.vtu", sol, time=0.25)
    text = path.read_text()
    assert 'format="binary"' in text and 'compressor="vtkZLibDataCompressor"' in text
    m = meshio.read(path)
    points, triangles, fields = solution_fields(sol)
    assert [c.type for c in m.cells] == ["triangle"] and np.array_equal(m.cells[0].data, triangles)
    assert np.array_equal(m.points[:, :2], points)
    assert np.array_equal(m.point_data["velocity"][:, :2], fields["velocity"])
    assert np.array_equal(m.point_data["pressure"], fields["pressure"])
    assert float(m.field_data["time"][0]) == 0.25
    # The exact velocity S x / 2 at every vertex.
    assert np.abs(m.point_data["velocity"][:, :2] - S / 2 * m.points[:, :2]).max() < 1e-12
    ascii_size = write_vtu(tmp_path / "a.vtu", points, triangles, fields, encoding="ascii").stat().st_size
    assert path.stat().st_size < 0.6 * ascii_size  # 0.51 here, at 200 vertices; less on larger meshes


@pytest.mark.parametrize("order", [2, 3])
def test_taylor_hood_on_curved_cells_is_written_at_its_order(tmp_path, semicircle, order, meshio):
    sol = _solve(semicircle, "taylor-hood", order, order)
    m = meshio.read(write_solution_vtu(tmp_path / f"p{order}.vtu", sol))
    (cells,) = m.cells
    assert cells.type == "VTK_LAGRANGE_TRIANGLE" and cells.data.shape == (sol.domain.ntri, len(lagrange_nodes(order)))
    X = m.points[:, :2]
    # The Lagrange nodes lie on the curved element maps: those on Γ1 on the curve (near r = 1),
    # not on the chords (sagitta 1 − cos(π/32) ≈ 4.8e-3).
    r = np.linalg.norm(X, axis=1)
    assert r.max() < 1 + 1e-4 and r.max() > 1 - 1e-4
    # P2/P3 velocity and pressure at the nodes: the velocity is S x / 2 up to the curved
    # geometry's own error (the quintic is not the circle).
    v = m.point_data["velocity"][:, :2]
    assert np.abs(v - S / 2 * X).max() < 1e-3
    assert np.all(np.isfinite(m.point_data["pressure"]))


def test_lagrange_node_order_is_vtks():
    # Vertices, then each edge's interior points in order, then the interior.
    lam = lagrange_nodes(3)
    assert np.allclose(lam[:3], np.eye(3))
    assert np.allclose(lam[3:5], [[2 / 3, 1 / 3, 0], [1 / 3, 2 / 3, 0]])  # edge 0-1
    assert np.allclose(lam[5:7], [[0, 2 / 3, 1 / 3], [0, 1 / 3, 2 / 3]])  # edge 1-2
    assert np.allclose(lam[7:9], [[1 / 3, 0, 2 / 3], [2 / 3, 0, 1 / 3]])  # edge 2-0
    assert np.allclose(lam[9], [1 / 3] * 3)
    assert len(lagrange_nodes(4)) == 15 and np.allclose(lagrange_nodes(4).sum(axis=1), 1)


def test_a_run_series_is_read_by_meshio_state_by_state(tmp_path, meshio):
    # The moving mesh with curved Taylor–Hood: each file must be its own state's geometry,
    # although the mesh is shared and moved on by the time the file is written.
    sc = nl.scenes.load("semicircle").with_values({
        "shape.M": 12, "numerics.t_end": 0.02, "numerics.element": "taylor-hood", "numerics.curved": True,
        "numerics.remesh": "when-needed", "output.vtk_every": 1, "output.figures": [], "output.animation": False})
    res = nl.run(sc, out=tmp_path)
    entries = read_pvd(tmp_path / "solution.pvd")
    assert len(entries) == res.nsteps + 1
    for (t, file), k in zip(entries, range(len(entries)), strict=True):
        m = meshio.read(tmp_path / file)
        R = np.linalg.norm(res.boundary_at(k), axis=1).max()
        assert np.linalg.norm(m.points[:, :2], axis=1).max() == pytest.approx(R, abs=1e-4), (k, t)
