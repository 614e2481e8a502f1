"""ParaView-readable output without meshio: one ``.vtu`` per saved step, a ``.pvd`` index.

The mesh changes every step (SPEC §3), so a time series is a ``.pvd`` collection of
separate VTK XML UnstructuredGrid files (NGSolve's ``VTKOutput`` and Firedrake's
``adaptive=True`` do the same). Everything is ASCII XML written with numpy and
``xml.etree``; points are padded to 3D and 2-vectors to 3 components, as ParaView
expects.

Examples
--------
>>> sol = StokesSolver(Physics(mu=1, S=2, gamma=1)).solve(mesh_domain(b))
>>> write_vtu("out/step_0000.vtu", *solution_fields(sol), time=0.0)
>>> write_pvd("out/run.pvd", [(0.0, "step_0000.vtu")])
"""

from __future__ import annotations

import io
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .errors import ParameterError

__all__ = ["mesh_arrays", "write_vtu", "write_pvd", "read_pvd", "PVDIndex", "solution_fields"]

_VTK_TRIANGLE = 5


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
    from .meshing import triangles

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


def _data_array(parent, name, values: np.ndarray, ncomp: int | None = None):
    """Append a ``DataArray`` of Float64 or Int64 values to `parent`."""
    is_int = np.issubdtype(values.dtype, np.integer)
    attrs = {"type": "Int64" if is_int else "Float64"}
    if name is not None:
        attrs["Name"] = name
    if ncomp is not None:
        attrs["NumberOfComponents"] = str(ncomp)
    attrs["format"] = "ascii"
    el = ET.SubElement(parent, "DataArray", attrs)
    # %.17g round-trips every float64 exactly.
    el.text = _text(values, "%d" if is_int else "%.17g")
    return el


def _pad3(a: np.ndarray) -> np.ndarray:
    """(n, 2) -> (n, 3) with a zero third column; (n, 3) unchanged."""
    return a if a.shape[1] == 3 else np.c_[a, np.zeros(len(a))]


def write_vtu(path, points, triangles, point_data: dict | None = None, time: float | None = None) -> Path:
    """Write a triangle mesh and vertex fields as an ASCII VTK XML UnstructuredGrid.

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

    Returns
    -------
    Path
        `path`.

    Raises
    ------
    ParameterError
        If the shapes do not fit together or a triangle names a missing vertex.
    """
    P = np.asarray(points, dtype=float)
    T = np.asarray(triangles)
    if P.ndim != 2 or P.shape[1] not in (2, 3):
        raise ParameterError(f"points must have shape (n, 2) or (n, 3), got {P.shape}")
    if T.ndim != 2 or T.shape[1] != 3 or (T.size and not np.issubdtype(T.dtype, np.integer)):
        raise ParameterError(f"triangles must be integers of shape (m, 3), got {T.dtype} {T.shape}")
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
    if time is not None:
        fd = ET.SubElement(grid, "FieldData")
        el = _data_array(fd, "time", np.array([float(time)]))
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
        _data_array(pd, name, a, 3 if a.ndim == 2 else None)
    pts = ET.SubElement(piece, "Points")
    _data_array(pts, "Points", _pad3(P), 3)
    cells = ET.SubElement(piece, "Cells")
    _data_array(cells, "connectivity", T)
    _data_array(cells, "offsets", 3 * np.arange(1, m + 1, dtype=np.int64))
    types = _data_array(cells, "types", np.full(m, _VTK_TRIANGLE, dtype=np.int64))
    types.set("type", "UInt8")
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
