"""How a run gets the mesh of each state (``numerics.remesh``).

``MESHERS`` is the registry: ``"every-step"`` builds a new mesh from the points for
every state (the paper's, SPEC §3; every stage of a Runge–Kutta step too);
``"when-needed"`` moves the last mesh with Γ1 and builds a new one only when the moved
one degrades (``ngslimb.mesh.moving``); ``"per-step"`` builds a new mesh for the state each
step starts from and moves it for the step's other stages (for one-stage methods the
same meshes as ``"every-step"``). Both
take the run's :class:`~ngslimb.mesh.domain.MeshSettings` (and its sizing, ``ngslimb.mesh.mesh_size``,
whose local sizes each new mesh gets) and give
``domain(boundary, timings=None) -> MeshedDomain``, ``new_step()`` (called when a step
ends) and a count ``nremesh``.
"""

from __future__ import annotations

from ..curve.boundary import Boundary
from ..registry import Registry
from .domain import MeshedDomain, MeshSettings, mesh_domain
from .moving import MovingMesh

__all__ = ["EveryStep", "MESHERS"]


class EveryStep:
    """A new mesh for every boundary (the paper's)."""

    name = "every-step"

    def __init__(self, settings: MeshSettings, sizing=None):
        self.settings, self.sizing = settings, sizing
        self.nremesh = 0

    def domain(self, boundary: Boundary, timings: dict | None = None) -> MeshedDomain:
        self.nremesh += 1
        field = None if self.sizing is None else self.sizing.field()
        return mesh_domain(boundary, self.settings, timings=timings, size_field=field)

    def new_step(self) -> None:
        """A step ends (nothing to do: every state gets its own mesh)."""


class _Entry:
    """A registry entry: a name and the class that makes the meshes."""

    def __init__(self, name: str, make):
        self.name, self._make = name, make

    def make(self, settings: MeshSettings, sizing=None):
        """The mesher for a run with these settings (and its sizing, ``ngslimb.mesh.mesh_size``: local sizes)."""
        return self._make(settings, sizing)

    def __repr__(self) -> str:
        return f"<mesher {self.name}>"


def _moving(settings: MeshSettings, sizing=None):
    return MovingMesh(settings, sizing=sizing)


def _per_step(settings: MeshSettings, sizing=None):
    return MovingMesh(settings, fresh_each_step=True, sizing=sizing)


#: Meshers by name (``numerics.remesh``).
MESHERS = Registry("numerics.remesh", [_Entry("every-step", EveryStep), _Entry("when-needed", _moving),
                                       _Entry("per-step", _per_step)])
