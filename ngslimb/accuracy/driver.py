"""The accuracy a scene asks for, around the loop of one run: ``ngslimb.simulate``.

:func:`simulate` chooses how a scene is run, by its accuracy keys:

- ``numerics.tol`` (or ``tol_rel``, whose default ``"auto"`` is the preset's: 1e−3 for a
  scene that sets no method key, :mod:`ngslimb.accuracy.preset`): runs chosen one after
  another from their estimates, until one meets the tolerance
  (:func:`ngslimb.accuracy.tol.run_to_tolerance`);
- ``numerics.estimate = "companions"``: the run, then its companion runs
  (:mod:`ngslimb.accuracy.estimate`), whose estimate the result carries;
- neither: the run itself (:func:`ngslimb.simulation.loop.simulate_once`).

``numerics.time_limit`` is one deadline for all of them. The result's scene is the run it
is (``tol_rel = "auto"`` resolved), which is what ``DIR/scene.toml`` repeats.

Every run is :func:`~ngslimb.simulation.loop.simulate_once`; this module only decides which,
and hands the observers the result that carries the estimate.
"""

from __future__ import annotations

import time

from ..curve.boundary import Boundary
from ..errors import ParameterError
from ..model.symmetry import SYMMETRIES
from ..simulation.loop import simulate_once
from ..simulation.observers import Checkpoint, Observer
from ..simulation.result import Result
from ..simulation.surface_scene import simulate_surface
from .estimate import ESTIMATES
from .preset import AUTO
from .tol import run_to_tolerance, tolerance_of

__all__ = ["simulate"]


def simulate(scene, *, integrator=None, solver=None, callback=None, observers=(), resume: Checkpoint | None = None,
             estimate_above: float | None = None, **numerics) -> Result:
    """Run a scene with the accuracy it asks for: a mesh and a Stokes solve per stage, the boundary moved by (27).

    Parameters
    ----------
    scene : Scene
    integrator : str or Integrator subclass, optional
        Overrides ``numerics.integrator``; a class is used as it is.
    solver : str or callable ``solver(K, b) -> x``, optional
        Overrides ``numerics.inverse``; a callable gets the system as a scipy CSC
        matrix and a right-hand side (scikit-fem's ``solver=``).
    callback : callable ``callback(integrator) -> bool | None``, optional
        Called after every step; returning False stops the run (status "stopped").
    observers : sequence of Observer
        Receive every state (:class:`~ngslimb.simulation.observers.Frame`), e.g. file writers and
        progress bars; their ``finish`` gets the result with its estimate, once.
    resume : Checkpoint, optional
        Go on from this state instead of Γ1(0); steps are numbered on from it.
    estimate_above : float, optional
        With ``numerics.estimate = "companions"``: where the spatial estimate alone is
        above this, the time companion is not run (its part NaN), and a run that fails
        is not estimated (``numerics.tol``'s runs that cannot be its result,
        :mod:`ngslimb.accuracy.tol`).
    **numerics
        Overrides of the scene's keys by name (``dt=1e-3``, ``element="taylor-hood"``),
        as in :meth:`Scene.replace`.

    Returns
    -------
    Result
        ``t``, ``boundaries`` and the per-step arrays cover the states from the start
        (or the checkpoint) on; ``nsteps`` counts from step 0. With an estimate, its
        ``estimate``; under ``numerics.tol``, its ``tolerance``.
    """
    wall0 = time.perf_counter()
    if numerics:
        scene = scene.replace(**numerics)
    if SYMMETRIES[scene.shape["symmetry"]].solid:
        return _in_three_dimensions(scene, observers, resume, wall0)
    tol = tolerance_of(scene)
    limit = scene.numerics["time_limit"]
    deadline = wall0 + limit if limit > 0 else None
    if tol == 0 and scene.numerics["tol_rel"] == AUTO:
        # The run's scene says what it was: no tolerance (its scene.toml repeats it whatever the default becomes).
        scene = scene.with_values({"numerics.tol_rel": 0.0})
    if tol > 0:
        if resume is not None:
            raise ParameterError("numerics.tol (or the default's tol_rel) chooses the run's M and rtol afresh: it "
                                 "does not resume; set numerics.tol = 0, numerics.tol_rel = 0 and the chosen keys "
                                 "(a run that ends writes them to DIR/scene.toml; summary.json's \"tolerance\" "
                                 "names them)")
        # Every run is shown to the observers (a progress line per run; the files are the last run's), but
        # they finish once, with the result that carries the tolerance's outcome.
        held = [_Unfinished(ob) for ob in observers]

        def one(sc, final, above=None):
            return _estimated(sc, integrator, solver, callback if final else None, held if final else (), None,
                              above, deadline)

        return _finished(run_to_tolerance(scene, tol, one, deadline=deadline), observers, wall0)
    return _finished(_estimated(scene, integrator, solver, callback, [_Unfinished(ob) for ob in observers], resume,
                                estimate_above, deadline), observers, wall0)


def _in_three_dimensions(scene, observers, resume, wall0: float):
    """A bud in three dimensions (``shape.symmetry = "none"``): its run (``ngslimb.simulation.surface_scene``),
    shown to the observers at its start and its end (a 3D run has no frames)."""
    if resume is not None:
        raise ParameterError("a bud in three dimensions does not resume from a checkpoint")
    for ob in observers:
        ob.start(scene, None)
    return _finished(simulate_surface(scene), observers, wall0)


def _estimated(scene, integrator, solver, callback, observers, resume, estimate_above, deadline) -> Result:
    """One run, and its companions where ``numerics.estimate`` asks for them (observers' finish not called)."""
    estimator = ESTIMATES.lookup(scene.numerics["estimate"])
    if not estimator.active:
        return simulate_once(scene, integrator=integrator, solver=solver, callback=callback, observers=observers,
                             resume=resume, deadline=deadline)
    # Too few points for the companions is bad input: say so before the run (ParameterError).
    estimator.check(scene.make_boundary() if resume is None else Boundary(resume.points))
    res = simulate_once(scene, integrator=integrator, solver=solver, callback=callback, observers=observers,
                        resume=resume, deadline=deadline)
    # Under numerics.tol (estimate_above given) a failed run is run again, not estimated; a run stopped at the
    # time limit has no time left for its companions.
    wanted = (estimate_above is None or res.status == "finished") and not res.time_limited
    if wanted and not res.interrupted and len(res.t) > 1:
        # Companion runs of the same scene (ngslimb.accuracy.estimate), with the same overrides.
        res.estimate = estimator.estimate(
            scene, res, lambda sc, start, integ: simulate_once(sc, integrator=integ, solver=solver, resume=start,
                                                               deadline=deadline),
            skip_time_above=estimate_above)
        res.diagnostics.update(res.estimate.columns(res.diagnostics["step"]))
    return res


def _finished(res: Result, observers, wall0: float) -> Result:
    """The result with the whole call's wall time, handed to the observers' ``finish``."""
    res.wall_time = time.perf_counter() - wall0
    for ob in observers:
        ob.finish(res)
    return res


class _Unfinished(Observer):
    """An observer's start and frames, without its finish (called once for runs that belong together)."""

    def __init__(self, observer):
        self.observer = observer

    def start(self, scene, checkpoint) -> None:
        self.observer.start(scene, checkpoint)

    def frame(self, frame) -> None:
        self.observer.frame(frame)
