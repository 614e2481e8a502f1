"""ParaView-readable output: one ``.vtu`` per saved step, a ``.pvd`` index.

The mesh changes every step (SPEC §3), so a time series is a ``.pvd`` collection of
separate VTK XML UnstructuredGrid files (NGSolve's ``VTKOutput`` and Firedrake's
``adaptive=True`` do the same). The data arrays are binary: zlib-compressed blocks,
base64-encoded inline (VTK's ``vtkZLibDataCompressor`` format, which ParaView, the
``vtk`` package and meshio read); ``encoding="ascii"`` writes them as text. Points
are padded to 3D and 2-vectors to 3 components, as ParaView expects.

A solution on P1 (the paper's MINI on the polygon) is written on the mesh's own
triangles with vertex values. Higher orders and curved elements are written as VTK
Lagrange triangles of the solution's order (:func:`write_solution_vtu`): positions and
fields at the element's Lagrange nodes, from the (curved, possibly deformed) element
map, so ParaView draws P2/P3 fields on curved cells at their order.

Examples
--------
>>> sol = StokesSolver(Physics(mu=1, S=2, gamma=1)).solve(mesh_domain(b))
>>> write_solution_vtu("out/step_0000.vtu", sol, time=0.0)
>>> write_pvd("out/run.pvd", [(0.0, "step_0000.vtu")])
"""

from __future__ import annotations

import base64
import io
import os
import struct
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import ParameterError
from ..mesh.domain import triangles

__all__ = ["mesh_arrays", "write_vtu", "write_pvd", "read_pvd", "PVDIndex", "solution_fields",
           "write_solution_vtu", "lagrange_nodes"]

_VTK_TRIANGLE = 5
_VTK_LAGRANGE_TRIANGLE = 69
_ENCODINGS = ("binary", "ascii")


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a mesh as numpy arrays.

    Parameters
    ----------
    mesh : ngsolve.Mesh or MeshedDomain

    Returns
    -------
    points : ndarray, shape (nv, 2)
        Vertex coordinates; row i is NGSolve's vertex i.
    triangles : ndarray of int, shape (ntri, 3)
        0-based vertex numbers of each triangle (Netgen's are 1-based).
    """

    if hasattr(mesh, "vertex_coordinates"):  # a MeshedDomain: its state's positions (a moved mesh)
        points = mesh.vertex_coordinates()
        mesh = mesh.mesh
    else:
        points = np.array(mesh.ngmesh.Coordinates(), dtype=float)[:, :2]
    return points, triangles(mesh.ngmesh)


def _text(values: np.ndarray, fmt: str) -> str:
    """Rows of `values` as whitespace-separated text, one tuple per line."""
    buf = io.StringIO()
    np.savetxt(buf, np.atleast_2d(values.reshape(len(values), -1)), fmt=fmt)
    return "\n" + buf.getvalue()


def _binary(values: np.ndarray) -> str:
    """`values` as one zlib block behind a UInt64 header [1, size, size, compressed size], base64."""
    raw = np.ascontiguousarray(values).tobytes()
    packed = zlib.compress(raw, 6)
    header = struct.pack("<4Q", 1, len(raw), len(raw), len(packed))
    return base64.b64encode(header).decode() + base64.b64encode(packed).decode()


def _data_array(parent, name, values: np.ndarray, ncomp: int | None = None, encoding: str = "binary",
                vtk_type: str | None = None):
    """Append a ``DataArray`` of Float64 or Int64 values (or `vtk_type`) to `parent`."""
    is_int = np.issubdtype(values.dtype, np.integer)
    vtk_type = vtk_type or ("Int64" if is_int else "Float64")
    attrs = {"type": vtk_type}
    if name is not None:
        attrs["Name"] = name
    if ncomp is not None:
        attrs["NumberOfComponents"] = str(ncomp)
    attrs["format"] = encoding
    el = ET.SubElement(parent, "DataArray", attrs)
    if encoding == "ascii":
        # %.17g round-trips every float64 exactly.
        el.text = _text(values, "%d" if is_int else "%.17g")
    else:
        dtype = {"Int64": "<i8", "Float64": "<f8", "UInt8": "u1"}[vtk_type]
        el.text = _binary(np.asarray(values).astype(dtype))
    return el


def _pad3(a: np.ndarray) -> np.ndarray:
    """(n, 2) -> (n, 3) with a zero third column; (n, 3) unchanged."""
    return a if a.shape[1] == 3 else np.c_[a, np.zeros(len(a))]


def write_vtu(path, points, triangles, point_data: dict | None = None, time: float | None = None,
              encoding: str = "binary") -> Path:
    """Write a triangle mesh and vertex fields as a VTK XML UnstructuredGrid.

    Parameters
    ----------
    path : str or Path
        The ``.vtu`` file (its folder must exist).
    points : array_like, shape (n, 2) or (n, 3)
        Vertex coordinates; 2D points are written with z = 0.
    triangles : array_like of int, shape (m, 3)
        0-based vertex numbers of each triangle.
    point_data : dict, optional
        Name -> array of shape (n,) (a scalar, e.g. "pressure") or (n, 2) / (n, 3)
        (a vector, e.g. "velocity", written with 3 components).
    time : float, optional
        Written as the field data array ``time`` (one value).
    encoding : {"binary", "ascii"}
        Compressed binary (default) or text.

    Returns
    -------
    Path
        `path`.

    Raises
    ------
    ParameterError
        If the shapes do not fit together or a triangle names a missing vertex.
    """
    T = np.asarray(triangles)
    if T.ndim != 2 or T.shape[1] != 3 or (T.size and not np.issubdtype(T.dtype, np.integer)):
        raise ParameterError(f"triangles must be integers of shape (m, 3), got {T.dtype} {T.shape}")
    return _write_grid(path, points, T, _VTK_TRIANGLE, point_data, time, encoding)


def _write_grid(path, points, cells: np.ndarray, cell_type: int, point_data, time, encoding) -> Path:
    """The UnstructuredGrid of `cells` (m, nodes per cell) of one VTK type over `points`."""
    if encoding not in _ENCODINGS:
        raise ParameterError(f"encoding must be one of {list(_ENCODINGS)}, got {encoding!r}")
    P = np.asarray(points, dtype=float)
    T = np.asarray(cells)
    if P.ndim != 2 or P.shape[1] not in (2, 3):
        raise ParameterError(f"points must have shape (n, 2) or (n, 3), got {P.shape}")
    T = T.astype(np.int64)
    n, m = len(P), len(T)
    if T.size and (T.min() < 0 or T.max() >= n):
        raise ParameterError(f"triangles refer to vertices outside 0..{n - 1} (range {T.min()}..{T.max()})")
    fields = {}
    for name, values in (point_data or {}).items():
        a = np.asarray(values, dtype=float)
        if a.ndim not in (1, 2) or len(a) != n or (a.ndim == 2 and a.shape[1] not in (2, 3)):
            raise ParameterError(f"point data {name!r} must have shape ({n},), ({n}, 2) or ({n}, 3), got {a.shape}")
        fields[str(name)] = a if a.ndim == 1 else _pad3(a)

    root = ET.Element("VTKFile", {"type": "UnstructuredGrid", "version": "0.1", "byte_order": "LittleEndian"})
    grid = ET.SubElement(root, "UnstructuredGrid")
    if encoding == "binary":
        root.set("header_type", "UInt64")
        root.set("compressor", "vtkZLibDataCompressor")
    if time is not None:
        fd = ET.SubElement(grid, "FieldData")
        # Text, always: one number, and readers look for it without decoding anything.
        el = _data_array(fd, "time", np.array([float(time)]), encoding="ascii")
        el.set("NumberOfTuples", "1")
    piece = ET.SubElement(grid, "Piece", {"NumberOfPoints": str(n), "NumberOfCells": str(m)})
    pd_attrs = {}
    scalars = [k for k, a in fields.items() if a.ndim == 1]
    vectors = [k for k, a in fields.items() if a.ndim == 2]
    if scalars:
        pd_attrs["Scalars"] = scalars[0]
    if vectors:
        pd_attrs["Vectors"] = vectors[0]
    pd = ET.SubElement(piece, "PointData", pd_attrs)
    for name, a in fields.items():
        _data_array(pd, name, a, 3 if a.ndim == 2 else None, encoding)
    pts = ET.SubElement(piece, "Points")
    _data_array(pts, "Points", _pad3(P), 3, encoding)
    cells = ET.SubElement(piece, "Cells")
    k = T.shape[1]
    _data_array(cells, "connectivity", T, encoding=encoding)
    _data_array(cells, "offsets", k * np.arange(1, m + 1, dtype=np.int64), encoding=encoding)
    _data_array(cells, "types", np.full(m, cell_type, dtype=np.int64), encoding=encoding, vtk_type="UInt8")
    ET.indent(root)
    path = Path(path)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path


class PVDIndex:
    """A ParaView ``.pvd`` collection (a time series of ``.vtu`` files), written as it grows.

    Every :meth:`add` rewrites the file beside itself and renames it over the old
    one, so the index is never half written and only lists complete files; the lines
    are kept, so a long run's index costs O(entries) per write, not an XML tree
    rebuilt each time (12 ms a write at 1800 entries).

    Parameters
    ----------
    path : str or Path
        The ``.pvd`` file.
    entries : iterable of (float, str or Path)
        (time, file) pairs to start with. A relative file name is written as given
        (ParaView reads it relative to the ``.pvd``); an absolute one is made relative
        to the ``.pvd``'s folder.
    """

    _HEAD = ("<?xml version='1.0' encoding='utf-8'?>\n"
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n  <Collection>\n')
    _TAIL = "  </Collection>\n</VTKFile>\n"

    def __init__(self, path, entries=()):
        self.path = Path(path)
        self._lines: list[str] = []
        self.files: set[str] = set()
        for t, file in entries:
            self._append(t, file)

    def _append(self, t: float, file) -> None:
        file = Path(file)
        if file.is_absolute():
            file = Path(os.path.relpath(file, self.path.parent.resolve()))
        name = file.as_posix()
        self._lines.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(name)} />\n')
        self.files.add(name)

    def add(self, t: float, file) -> None:
        """List one more file at time t and rewrite the index."""
        self._append(t, file)
        self.write()

    def write(self) -> Path:
        """Write the index (atomically)."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(self._HEAD + "".join(self._lines) + self._TAIL, encoding="utf-8")
        os.replace(tmp, self.path)
        return self.path


def write_pvd(path, entries) -> Path:
    """Write a ParaView ``.pvd`` collection: a time series of ``.vtu`` files.

    Parameters
    ----------
    path : str or Path
        The ``.pvd`` file.
    entries : iterable of (float, str or Path)
        (time, file) pairs, in the order to list them (see :class:`PVDIndex`).

    Returns
    -------
    Path
        `path`.
    """
    return PVDIndex(path, entries).write()


def read_pvd(path) -> list[tuple[float, str]]:
    """The (time, file) entries of a ``.pvd`` collection, in file order."""
    root = ET.parse(path).getroot()
    return [(float(ds.get("timestep")), ds.get("file")) for ds in root.iter("DataSet")]


def _vertex_values(gf, points: np.ndarray) -> np.ndarray:
    """Values of a scalar GridFunction at the mesh vertices, shape (nv,).

    In NGSolve's H1 space the first nv dofs belong to the vertices, in vertex order,
    and the higher-order (edge, cell) shape functions vanish at vertices, so those dofs
    are the vertex values for any order (checked in tests/test_vtk.py). Other spaces
    are evaluated point by point.
    """
    space = gf.space
    nv = len(points)
    if space.type == "h1ho" and space.ndof >= nv and not space.is_complex:
        return np.array(gf.vec.FV().NumPy()[:nv], dtype=float)
    mesh = space.mesh
    return np.array([gf(mesh(float(x), float(y))) for x, y in points], dtype=float)


def solution_fields(solution) -> tuple[np.ndarray, np.ndarray, dict]:
    """Mesh and vertex fields of a Stokes solution, ready for :func:`write_vtu`.

    Parameters
    ----------
    solution : StokesSolution

    Returns
    -------
    points : ndarray, shape (nv, 2)
    triangles : ndarray of int, shape (ntri, 3)
    fields : dict
        ``"velocity"``: v_h at the vertices, shape (nv, 2); ``"pressure"``: p_h at
        the vertices, shape (nv,). Bubbles and higher-order terms are not seen:
        these are nodal values, which is what ParaView interpolates linearly.
    """
    points, triangles = mesh_arrays(solution.domain)
    velocity = solution.vertex_velocity(np.arange(len(points)))
    pressure = _vertex_values(solution.pressure, points)
    return points, triangles, {"velocity": velocity, "pressure": pressure}


def lagrange_nodes(n: int) -> np.ndarray:
    """Barycentric coordinates of the nodes of a VTK Lagrange triangle of order n, shape (N, 3).

    VTK's order: the three vertices, then n − 1 points on each edge (v0→v1, v1→v2,
    v2→v0), then the interior points as a Lagrange triangle of order n − 3 (recursively).
    """
    if n < 1:
        raise ParameterError(f"Lagrange order must be >= 1, got {n!r}")
    corners = np.eye(3)
    out = [corners[0], corners[1], corners[2]]
    for a, b in ((0, 1), (1, 2), (2, 0)):
        for k in range(1, n):
            out.append((n - k) / n * corners[a] + k / n * corners[b])
    if n >= 3:
        inner = lagrange_nodes(n - 3) if n > 3 else np.array([[1 / 3, 1 / 3, 1 / 3]])
        if n > 3:
            # The inner triangle's corners are (n−2, 1, 1)/n and its rotations.
            sub = (np.ones((3, 3)) + (n - 3) * np.eye(3)) / n
            inner = inner @ sub
        out.extend(inner)
    return np.array(out)


def _field_order(solution) -> int:
    """The Lagrange order a solution's files need: its velocity order and its geometry's."""
    order = solution.spaces.order if solution.spaces.name != "mini" else 1
    return max(order, solution.domain.geometry_order)


def write_solution_vtu(path, solution, time: float | None = None, encoding: str = "binary",
                       order: int | None = None, extra: dict | None = None) -> Path:
    """Write v_h and p_h of a solution as a ``.vtu``, at their polynomial order.

    Order 1 (the paper's MINI on the polygon): the mesh's triangles and vertex values,
    as :func:`write_vtu`. Order n ≥ 2 (Taylor–Hood, or a curved Γ1): each triangle a VTK
    Lagrange triangle of order n, its nodes placed by the element map (curved and
    deformed meshes included) and the fields evaluated there.

    Parameters
    ----------
    path : str or Path
    solution : StokesSolution
    time : float, optional
    encoding : {"binary", "ascii"}
    order : int, optional
        The Lagrange order; default the larger of the velocity's and the geometry's.
    extra : dict, optional
        More scalar GridFunctions on the same mesh (the fields of ``ngslimb.fem.fields``),
        written under their names.

    Returns
    -------
    Path
    """
    n = _field_order(solution) if order is None else int(order)
    if n == 1:
        points, triangles, fields = solution_fields(solution)
        fields.update({k: _vertex_values(gf, points) for k, gf in (extra or {}).items()})
        return write_vtu(path, points, triangles, fields, time=time, encoding=encoding)
    import ngsolve as ng

    mesh = solution.domain.mesh
    lam = lagrange_nodes(n)
    # NGSolve's reference triangle has its vertices at (1, 0), (0, 1), (0, 0).
    ir = ng.IntegrationRule([(float(a), float(b)) for a, b, _ in lam], [0.0] * len(lam))
    with solution.domain.in_place():  # a moving mesh may be at a later state by now
        mp = mesh.MapToAllElements(ir, ng.VOL)
        X = np.asarray(ng.CF((ng.x, ng.y))(mp)).reshape(-1, 2)
        v = np.asarray(solution.velocity(mp)).reshape(-1, 2)
        p = np.asarray(solution.pressure(mp)).reshape(-1)
        more = {k: np.asarray(gf(mp)).reshape(-1) for k, gf in (extra or {}).items()}
    cells = np.arange(len(X), dtype=np.int64).reshape(-1, len(lam))
    return _write_grid(path, X, cells, _VTK_LAGRANGE_TRIANGLE, {"velocity": v, "pressure": p, **more}, time,
                       encoding)
