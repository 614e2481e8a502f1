"""3D runs (ngslimb.simulation.surface_run): uniform growth at forward Euler's exact rate, the volume
balance, a non-uniform γ that breaks the symmetry, and a failing step that stops the run keeping what it
computed."""

import numpy as np
import pytest

import ngslimb as nl

from ngslimb.curve.surface import Surface
from ngslimb.errors import ParameterError
from ngslimb.model.physics3d import Physics3D
from ngslimb.simulation.surface_run import SURFACE_INTEGRATORS, run_surface
from ngslimb.simulation.surface_scene import physics_of, skin_of

GAMMA = "1 - 0.6*exp(-((y - 0.5)**2 + z**2)/0.1)"


@pytest.mark.parametrize("skin", ["free-surface", "paper"])
def test_uniform_growth_follows_eulers_exact_radius(skin):
    # v·ν = SR/3 on the sphere, so forward Euler gives R0 (1 + SΔt/3)^N up to the spatial error of v·ν
    # (about 1 % at level 4 at the worst vertex, 0.1 % on average: the mean radius is the clean one).
    S, dt, N = 2.0, 0.02, 5
    run = run_surface(Surface.hemisphere(level=4), Physics3D(S=S), dt=dt, t_end=N * dt, skin=skin, smoothing=0)
    assert run.status == "finished" and run.nsteps == N, run.message
    R = np.linalg.norm(run.surfaces[-1].vertices, axis=1)
    exact = (1 + S * dt / 3) ** N
    assert abs(R.mean() - exact) < 2e-3, (R.mean(), exact)
    assert np.abs(R - exact).max() < 1.5e-2
    # The volume grows at ∫S dV (the inscribed polyhedron's, so relative errors alike).
    assert np.abs(run.volume_balance_rel).max() < 6e-3, run.volume_balance_rel


@pytest.mark.parametrize("integrator", sorted(SURFACE_INTEGRATORS))
def test_every_integrator_takes_a_step(integrator):
    run = run_surface(Surface.hemisphere(level=3), Physics3D(S=1.0), dt=0.05, t_end=0.05, integrator=integrator)
    # one solve per stage, and one on the last state (its velocity, its volume solution)
    assert run.status == "finished" and run.nsolves == len(SURFACE_INTEGRATORS[integrator][2]) + 1
    assert run.volume[-1] > run.volume[0] and set(run.timings) >= {"meshing", "assembly", "solve"}


@pytest.mark.parametrize("skin, lean", [("paper", 1e-3), ("free-surface", 1e-4)])
def test_a_nonuniform_gamma_grows_the_bud_asymmetrically(skin, lean):
    # γ is low around the line (y, z) = (0.5, 0): the skin there pulls less and the bud leans to +y;
    # γ is even in z, so it does not lean in z. The free surface also slides towards high γ (the
    # tangential force w·∇Γγ), which carries tissue away from the slack side: it leans far less.
    run = run_surface(Surface.hemisphere(level=4), Physics3D(S=1.0, gamma=GAMMA), dt=0.1, t_end=0.5, smoothing=2,
                      skin=skin)
    assert run.status == "finished", run.message
    s = run.surfaces[-1]
    c = (s.vertex_areas[:, None] * s.vertices).sum(axis=0) / s.area
    # Measured, the skin's centroid at t = 0.5: paper y = 5.2e-3 (z: -5e-5), free surface y = 2.6e-4 (z: 3e-6;
    # z is the mesh's round-off asymmetry).
    assert c[1] > lean and abs(c[2]) < 0.05 * c[1], c


def test_a_failing_step_stops_the_run_keeping_what_it_computed():
    run = run_surface(Surface.hemisphere(level=4), Physics3D(S=1.0, gamma=GAMMA), dt=0.1, t_end=50.0,
                      smoothing=0, max_steps=3)
    assert run.status == "failed" and "max_steps" in run.message
    run = run_surface(Surface.hemisphere(level=4), Physics3D(S=0.0, gamma="1 + 20*exp(-((x-1)**2)/0.01)"),
                      dt=1.0, t_end=5.0, smoothing=0)
    assert run.status == "failed" and "step 1" in run.message, run.message
    assert len(run.surfaces) == 1 and run.nsteps == 0


def test_bad_parameters_are_refused():
    s = Surface.hemisphere(level=3)
    with pytest.raises(ParameterError, match="integrator"):
        run_surface(s, Physics3D(), dt=0.1, t_end=1.0, integrator="rk9")
    with pytest.raises(ParameterError, match="dt"):
        run_surface(s, Physics3D(), dt=-0.1, t_end=1.0)


@pytest.mark.slow
def test_an_elongating_bud_gets_more_skin_vertices_where_its_edges_stretch():
    """Point management in 3D: edges above 1.25 × Γ1(0)'s mean are split; the triangles stay round."""
    sc = nl.scenes.Scene("tip", shape={"kind": "semicircle", "M": 12, "R0": 1.0, "symmetry": "none"},
                         physics={"mu": 1.0, "S": "0.2 + 16*exp(-((x-1)**2 + y**2 + z**2)/0.05)", "gamma": 1.0},
                         numerics={"dt": 0.05, "t_end": 0.3, "skin": "free-surface"})
    run = run_surface(skin_of(sc), physics_of(sc), dt=0.05, t_end=0.3, skin="free-surface", refine=1.25)
    first, last = run.surfaces[0], run.surfaces[-1]
    assert run.status == "finished" and len(last.vertices) > len(first.vertices)  # measured 104 -> 126
    E = last.edges
    assert np.linalg.norm(last.vertices[E[:, 1]] - last.vertices[E[:, 0]], axis=1).max() <= 1.25 * first.h * 1.0001
    assert last.quality().min() > 0.6 and last.vertices[:, 0].max() > 1.3  # measured 0.75 and 1.35
