"""Meshes of Ω from the points (ngslimb.mesh.domain): Netgen's passes, its time limit, bad triangles caught."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")
from ngslimb import scenes, shapes, simulate
from ngslimb.errors import MeshingError
from ngslimb.mesh.domain import _check_triangles, mesh_domain


def test_fewer_netgen_passes_give_other_meshes_and_the_same_exact_semicircle():
    from ngslimb import ParameterError
    from ngslimb.mesh.domain import MeshSettings

    b = shapes.semicircle(M=32)
    full, quick = mesh_domain(b, n_axis=20), mesh_domain(b, MeshSettings(n_axis=20, passes=0))
    nv = (len(full.vertex_coordinates()), len(quick.vertex_coordinates()))
    assert nv[0] == 200 and nv[1] != 200, nv  # passes = 3 is Netgen's own: the paper's mesh
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.025,
                                                "numerics.mesh_passes": 0})
    res = simulate(sc)
    R = (1 + 2 * 0.005 / 2) ** 5
    assert np.abs(np.linalg.norm(res.final_boundary, axis=1) - R).max() < 1e-12
    with pytest.raises(ParameterError, match="numerics.mesh_passes must be an integer from 0 to 10"):
        sc.with_values({"numerics.mesh_passes": 11})


def test_mesher_time_limit():
    b = shapes.semicircle(M=32)
    with pytest.raises(MeshingError, match="did not finish meshing within"):
        mesh_domain(b, maxh=2e-3, time_limit=0.05)
    # The terminate flag is reset: the next mesh is fine.
    assert mesh_domain(b).ntri == 346


class _FakeNetgenMesh:
    """What _check_triangles reads of a Netgen mesh: coordinates and triangles (1-based)."""

    def __init__(self, X, tri):
        self._X, self._tri = np.asarray(X, float), np.asarray(tri) + 1

    def Coordinates(self):
        return self._X

    def Elements2D(self):
        tri = self._tri

        class _E:
            def NumPy(self):
                return {"nodes": tri}

        return _E()


def test_inverted_and_degenerate_triangles_are_reported():
    X = [(0, 0), (1, 0), (0, 1), (2, 1e-9), (2, 1)]
    _check_triangles(_FakeNetgenMesh(X, [(0, 1, 2), (1, 4, 2)]))  # a good mesh passes
    with pytest.raises(MeshingError, match="inverted triangle near"):
        _check_triangles(_FakeNetgenMesh(X, [(0, 1, 2), (1, 4, 2), (0, 3, 1)]))
    with pytest.raises(MeshingError, match="degenerate triangle near"):
        _check_triangles(_FakeNetgenMesh(X, [(0, 1, 2), (1, 4, 2), (0, 1, 3)]))
