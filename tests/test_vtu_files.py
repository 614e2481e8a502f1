"""ParaView files checked with a real reader (meshio): compressed binary, P2/P3 on curved cells at their order."""

import numpy as np
import pytest

pytest.importorskip("ngsolve")
meshio = pytest.importorskip("meshio")

import ngslimb as nl
from ngslimb.output.vtk import lagrange_nodes, read_pvd, solution_fields, write_solution_vtu, write_vtu

S = 2.0


@pytest.fixture(scope="module")
def semicircle():
    return nl.shapes.semicircle(M=16)


def _solve(b, element, order, geometry_order):
    dom = nl.mesh_domain(b, geometry_order=geometry_order, curve=b.curve("quintic") if geometry_order > 1 else None)
    return nl.StokesSolver(nl.Physics(1.0, S, 1.0), element, order).solve(dom)


def test_p1_file_is_binary_and_round_trips(tmp_path, semicircle):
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
def test_taylor_hood_on_curved_cells_is_written_at_its_order(tmp_path, semicircle, order):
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


def test_a_run_series_is_read_by_meshio_state_by_state(tmp_path):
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
