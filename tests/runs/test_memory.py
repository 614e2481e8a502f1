"""Resident memory stays flat on every mesh path (mesher × geometry).

A mesh with a deformation (the fit of a curved Γ1, a moved mesh) and its
deformation refer to each other inside NGSolve, where Python's collector cannot see
it (``geometry.set_deformation``); unbroken, every curved mesh of the semicircle at
M = 32 stays in memory (about 0.3 MB each: +6 MB over 20 steps). The noise of these
readings, with a collection and ``malloc_trim`` before each, is below 1 MB.
"""

import ctypes
import gc

import pytest

pytest.importorskip("ngsolve")

from ngslimb import scenes, shapes, simulate
from ngslimb.mesh.domain import mesh_domain
from ngslimb.simulation.observers import Observer

PATHS = [("every-step", False), ("every-step", True), ("when-needed", False), ("when-needed", True)]
LIMIT_MB = 4.0


def rss_mb() -> float:
    """Resident memory after a collection, MB (glibc's malloc_trim halves the noise where it exists)."""
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def _semicircle(remesh, curved, steps):
    return scenes.load("semicircle").with_values({"numerics.t_end": steps * 5e-3, "numerics.remesh": remesh,
                                                  "numerics.curved": curved})


class _Spaces(Observer):
    """Keeps the velocity space of every state: it keeps the C++ mesh alive, not the Python one."""

    def __init__(self):
        self.spaces = []

    def frame(self, frame):
        if frame.solution is not None:
            self.spaces.append(frame.solution.spaces.V)


def test_a_deformed_mesh_is_freed_with_its_domain():
    b = shapes.semicircle(M=16)
    d = mesh_domain(b, curve=b.curve("spline"), geometry_order=2)
    space = d.deformation.space
    del d
    gc.collect()
    assert space.mesh.deformation is None


@pytest.mark.parametrize("remesh, curved", PATHS)
def test_no_mesh_keeps_its_deformation_after_the_run(remesh, curved):
    # Three-bumps moves unevenly: the moving mesh is rebuilt during the run too.
    sc = scenes.load("three-bumps").with_values({"shape.M": 24, "numerics.dt": 5e-3, "numerics.t_end": 0.03,
                                                 "numerics.n_axis": 8, "numerics.remesh": remesh,
                                                 "numerics.curved": curved})
    seen = _Spaces()
    res = simulate(sc, observers=[seen])
    assert res.success, res.message
    del res
    gc.collect()
    spaces = {id(V): V for V in seen.spaces}  # one per mesh: the solver keeps a mesh's spaces
    assert len(spaces) == (7 if remesh == "every-step" else 1)
    assert all(V.mesh.deformation is None for V in spaces.values())


def _growth_within_a_run(remesh, curved, first, last):
    rss = {}

    def at(stepper):
        if stepper.nsteps in (first, last):
            rss[stepper.nsteps] = rss_mb()

    res = simulate(_semicircle(remesh, curved, last), callback=at)
    assert res.success, res.message
    return rss[last] - rss[first], res


# The straight paths never held a deformation; their readings are the slow test's, as are those of a new
# curved mesh every step (whose freed deformations the test above checks on every path).
@pytest.mark.parametrize("remesh, curved", [p if p == ("when-needed", True)
                                            else pytest.param(*p, marks=pytest.mark.slow) for p in PATHS])
def test_memory_flat_within_a_run(remesh, curved):
    growth, res = _growth_within_a_run(remesh, curved, 15, 35)
    assert growth < LIMIT_MB, f"{remesh}, curved={curved}: RSS grew {growth:.1f} MB over 20 steps ({res.meshes} meshes)"


@pytest.mark.slow
@pytest.mark.parametrize("remesh, curved", PATHS)
def test_memory_flat_over_three_hundred_steps(remesh, curved):
    growth, res = _growth_within_a_run(remesh, curved, 50, 350)
    assert growth < LIMIT_MB, f"{remesh}, curved={curved}: RSS grew {growth:.1f} MB over 300 steps"
