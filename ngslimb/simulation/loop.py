"""The loop of one run: mesh, solve, move, record (SPEC §3).

:func:`simulate_once` runs a :class:`~ngslimb.scene.scene.Scene` once and returns a
:class:`~ngslimb.simulation.result.Result`. A run is composed from parts, each with one job:
the scene's numerics (``ngslimb.simulation.numerics.compose``) choose the element, geometry,
mesher, κ source, surface tension, integrator, point manager and linear solver; a
:class:`~ngslimb.stepping.rhs.RightHandSide` meshes and solves; the integrator moves the
points (27); a :class:`~ngslimb.simulation.history.History` records; guards
(``ngslimb.simulation.guards``) stop a run before it goes wrong; observers
(``ngslimb.simulation.observers``) write files and show progress.

It never raises for a run that goes wrong: a boundary that becomes invalid, a
mesher or solver failure, a non-finite velocity each end the run with
``status = "failed"`` and a message naming the step, the time and the reason, and
everything computed up to then is kept. Only invalid input raises (ParameterError).

One run only: ``numerics.estimate`` (companion runs) and ``numerics.tol`` (runs chosen
from estimates) drive several runs, and live above this loop, in the accuracy layer
(``ngslimb.accuracy.driver.simulate``, which is ``ngslimb.simulate``), which calls it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np

from ..curve.boundary import Boundary
from ..errors import NgslimbError, ParameterError
from ..stepping.rhs import RightHandSide
from .history import MAX_SAVED, History, Start
from .observers import Checkpoint, Frame
from .result import PHASES, Result

__all__ = ["simulate_once"]

log = logging.getLogger(__name__)


def simulate_once(scene, *, integrator=None, solver=None, callback=None, observers=(),
                  resume: Checkpoint | None = None, deadline: float | None = None) -> Result:
    """Run a scene once: a mesh and a Stokes solve per stage, the boundary moved by (27).

    Parameters
    ----------
    scene : Scene
        ``numerics.estimate`` is not looked at here; a scene with ``numerics.tol`` or
        ``numerics.tol_rel`` set is refused (several runs: ``ngslimb.simulate``). ``tol_rel =
        "auto"`` (the default) is ``ngslimb.simulate``'s to read: here the method runs as written.
    integrator : str or Integrator subclass, optional
        Overrides ``numerics.integrator``; a class is used as it is.
    solver : str or callable ``solver(K, b) -> x``, optional
        Overrides ``numerics.inverse``; a callable gets the system as a scipy CSC
        matrix and a right-hand side (scikit-fem's ``solver=``).
    callback : callable ``callback(integrator) -> bool | None``, optional
        Called after every step; returning False stops the run (status "stopped").
    observers : sequence of Observer
        Receive every state (:class:`~ngslimb.simulation.observers.Frame`), e.g. file writers and
        progress bars, and the result at the end (``finish``).
    resume : Checkpoint, optional
        Go on from this state instead of Γ1(0); steps are numbered on from it.
    deadline : float, optional
        A ``time.perf_counter()`` value the run stops at (after the step it is taking; status
        "stopped", ``time_limited``); None: ``numerics.time_limit`` seconds from now, if set.

    Returns
    -------
    Result
        ``t``, ``boundaries`` and the per-step arrays cover the states from the start
        (or the checkpoint) on; ``nsteps`` counts from step 0.

    Raises
    ------
    ParameterError
        For a scene asking for ``numerics.tol`` (or ``tol_rel``).
    """
    wall0 = time.perf_counter()
    if scene.numerics["tol"] or scene.numerics["tol_rel"] not in (0, "auto"):
        raise ParameterError("numerics.tol chooses several runs: ngslimb.simulate runs them "
                             "(ngslimb.accuracy.driver), this function runs one")
    limit = scene.numerics["time_limit"]
    if deadline is None and limit > 0:
        deadline = wall0 + limit
    run = _Run(scene, scene.compose(integrator=integrator, solver=solver), resume, observers, callback, deadline)
    res = run.execute()
    res.wall_time = time.perf_counter() - wall0
    (log.info if res.status == "finished" else log.warning)(
        "scene %s %s: %s; %d steps, %.3g ms/step", scene.name, res.status, res.message, res.nsteps, res.ms_per_step
    )
    for ob in run.observers:
        ob.finish(res)
    return res


class _Run:
    """One run's parts and its loop (see the module docstring)."""

    def __init__(self, scene, num, resume, observers, callback, deadline=None):
        self.scene, self.num, self.resume = scene, num, resume
        self.observers, self.callback, self.deadline = list(observers), callback, deadline
        self.res = Result(scene=scene, timings=dict.fromkeys(PHASES, 0.0), numerics=num.describe())
        self.physics = scene.make_physics()
        start = Start.of(scene, resume, num.symmetry.measure)
        size = num.cost(start.boundary)
        log.info("about %.3g triangles, %.3g unknowns, %d solves per step", size["triangles"], size["unknowns"],
                 size["solves_per_step"])
        self.rhs = RightHandSide(self.physics, num, timings=self.res.timings)
        self.fields = scene.make_fields(self.physics)  # None for a scene without fields
        self.stepper = num.integrator(self.rhs, start.boundary, t0=start.t, dt=num.dt, t_end=num.t_end,
                                      max_chord_change=num.max_chord_change, **num.integrator_options)
        self.stepper.nsteps = self.n = self.n0 = start.step
        self.schedule = num.schedule(scene.output_times)
        self.guards = tuple(g.fresh() for g in num.guards)  # this run's own (some remember earlier states)
        N = self.schedule.N
        every = scene.output["save_every"] or (1 if N is None else max(1, math.ceil(N / MAX_SAVED)))
        self.history = History(start, every, num.curve, measure=num.symmetry.measure)
        # Point management's target spacing is Γ1(0)'s, also when resuming.
        self.manage = num.make_point_manager(start.boundary if resume is None else scene.make_boundary())

    def execute(self) -> Result:
        """The loop: steps until t_end, a failure, a guard or the callback ends it."""
        for w in self.scene.warnings:
            log.warning("%s", w)
        for note in self.scene.notes:
            log.info("%s", note)
        for ob in self.observers:
            ob.start(self.scene, self.resume)
        st = self.stepper
        log.info("scene %s: %s; from step %d, t = %g, M = %d", self.scene.name, self.num.describe(), self.n,
                 st.t, st.boundary.M)
        loop0 = time.perf_counter()
        status, message = "running", None
        try:
            if self.fields is not None:
                # A resumed run's growth integral waits for the fields it reads (restored on this mesh).
                domain = self.rhs.solve(st.t, st.boundary, mesh_only=True, growth=self.resume is None).domain
                if self.resume is not None and self.resume.fields is not None:
                    self.fields.restore(self.resume.fields, domain)
                else:
                    if self.resume is not None:
                        log.warning("the fields start again from their initial values (the checkpoint has none)")
                    self.fields.values_on(domain)
            while status == "running" and not self.schedule.done(self.n, st.t):
                status, message = self.advance()
        except NgslimbError as exc:
            status, message = "failed", f"step {st.nsteps + 1}, from t = {st.t:.6g}: {exc}"
        except KeyboardInterrupt:
            # The step being taken is dropped (advance): the run ends at the last step it completed.
            status, message = "stopped", f"interrupted after step {st.nsteps} (t = {st.t:.6g})"
            self.res.interrupted = True
        if status == "running":
            status, message = "finished", self._finished_message()
        self.res.loop_time = time.perf_counter() - loop0
        self.history.save_last(st.nsteps, st.t, st.boundary)
        status, message = self._last_state(status, message)
        self.history.result(self.res, st)
        self.res.status, self.res.message = status, message
        self.res.meshes = self.rhs.mesher.nremesh
        if self.fields is not None:
            fs = self.fields
            if fs.domain is not None:  # the last state's fields go with its checkpoint
                self.res.checkpoint = dataclasses.replace(self.res.checkpoint, fields=fs.snapshot())
            self.res.fields = {"remesh_errors": np.array(fs.remesh_errors), "peclet": fs.peclet,
                               "ms_per_step": 1e3 * fs.seconds / max(st.nsteps - self.n0, 1)}
        return self.res

    def advance(self) -> tuple[str, str | None]:
        """One step: integrate, book the state it started from, manage the points, check.

        A Ctrl-C before the new state is booked drops the step: the integrator (and the fields) go back to
        the state it started from, so that the run's last state, its checkpoint and its area_expected are
        those of the last step completed, whatever the interrupt cut short (a solve, a file an observer
        writes, the field step).
        """
        st = self.stepper
        before = (st.boundary, st.t, st.nsteps, st.last_dt)
        fields = None if self.fields is None else self.fields.mark()
        booked = len(self.history.t_all)
        try:
            return self._advance()
        except KeyboardInterrupt:
            if len(self.history.t_all) == booked:
                st.boundary, st.t, st.nsteps, st.last_dt = before
                if fields is not None:
                    self.fields.back_to(fields)
            raise

    def _advance(self) -> tuple[str, str | None]:
        st, tm = self.stepper, self.res.timings
        b_n, t_n, n = st.boundary, st.t, self.n
        h_req = self.schedule.step_size(n)
        land = self.schedule.landing(n, t_n)
        t0, before = time.perf_counter(), sum(tm.values())
        ok, why = st.step(h_req, land_at=land) if land is not None else st.step(h_req)
        h = st.last_dt if ok else (h_req if h_req is not None else st.dt)
        ms = 1e3 * (time.perf_counter() - t0)
        tm["move"] += ms / 1e3 - (sum(tm.values()) - before)
        solve = self.rhs.solved(b_n)
        self.rhs.keep_only(st.boundary)
        self._notify(self.history.arrive(n, t_n, h, b_n, solve, ms, **self._field_state(solve)))
        if not ok:
            return "failed", f"step {n + 1}, from t = {t_n:.6g}: {why}"
        b_new = self._manage(st.boundary)
        if self.fields is not None:
            self._step_fields(solve, b_new, st.t, h)
        warning = None
        for g in self.guards:
            w = g.check(b_new, st)
            if w and g.advisory:  # noted, the run goes on
                log.warning("scene %s, step %d: %s", self.scene.name, n + 1, w)
                self.res.advice.append(f"step {n + 1}: {w}")
            elif w and warning is None:
                warning = w
        N = self.schedule.N
        # The last step, and a state at one of output.times (landed on exactly), are always saved.
        self.history.step(n + 1, st.t, b_new, h, last=n + 1 == N or st.t in self.schedule.stops)
        self.n = n + 1
        if N is not None and N >= 10 and self.n % max(1, N // 10) == 0:
            log.info("step %d/%d t = %.6g area = %.6g", self.n, N, st.t, b_new.area)
        if warning:
            # The state is kept: it is valid, only about to go wrong.
            return "failed", f"step {self.n}, t = {st.t:.6g}: {warning}"
        if self.callback is not None and self.callback(st) is False:
            return "stopped", f"stopped by the callback after step {self.n} (t = {st.t:.6g})"
        if self.deadline is not None and time.perf_counter() >= self.deadline and not self.schedule.done(self.n, st.t):
            self.res.time_limited = True
            limit = self.scene.numerics["time_limit"]
            return "stopped", (f"time limit{f' of {limit:g} s' if limit > 0 else ''} reached after step {self.n} "
                               f"(t = {st.t:.6g})")
        return "running", None

    def _field_state(self, solve) -> dict:
        """The fields of the current state for its Frame: ∫Ω c, and for the observers their values on
        the state's mesh (nothing without fields)."""
        if self.fields is None or self.fields.domain is None:
            return {}
        values = snapshot = None
        if self.observers and solve is not None and solve.domain is not None:
            values = dict(self.fields.values_on(solve.domain))
            snapshot = self.fields.snapshot()  # for a checkpoint of this state
        return {"fields": dict(self.fields.current_totals), "field_values": values, "field_snapshot": snapshot}

    def _step_fields(self, solve, b_new: Boundary, t_new: float, h: float) -> None:
        """The field step of the splitting: with the step's first velocity, from the state's mesh
        to the new state's, which the next Stokes solve then uses (``RightHandSide.solve``)."""
        fs = self.fields
        if solve is None or solve.solution is None:
            raise NgslimbError("the fields need the Stokes velocity of the step")
        new = self.rhs.solved(b_new)
        domain = new.domain if new is not None else self.rhs.solve(t_new, b_new, mesh_only=True, growth=False).domain
        vel = solve.solution.vertex_velocity(np.arange(solve.domain.nv))
        fs.step(h, t_new, vel, new_domain=domain, velocity_domain=solve.domain)
        if new is None:
            self.rhs.solve(t_new, b_new, mesh_only=True)  # the growth integral again, with the new fields
        self.res.timings["fields"] = fs.seconds

    def _manage(self, b: Boundary) -> Boundary:
        """The boundary after point management (the integrator goes on from it)."""
        if self.manage is None:
            return b
        t0 = time.perf_counter()
        b_new, changed = self.manage(b)
        if changed:
            self.stepper.boundary = b_new  # an FSAL pair then solves afresh on it
            self.history.managed += 1
        self.res.timings["move"] += time.perf_counter() - t0
        return b_new

    def _finished_message(self) -> str:
        """The steps to t_end counted from step 0; a resumed run says which of them it took."""
        st, t_end = self.stepper, self.num.t_end
        here = "" if not self.n0 else (f"steps {self.n0 + 1}-{st.nsteps} in this run" if st.nsteps > self.n0
                                       else "no step in this run")
        if self.schedule.adaptive:
            counts = f"{st.nrejected} rejected, {st.nsolves} solves"
            return f"reached t_end = {t_end:g} in {st.nsteps} steps ({here + ': ' if here else ''}{counts})"
        return f"reached t_end = {t_end:g} in {self.schedule.N} steps" + (f" ({here})" if here else "")

    def _last_state(self, status: str, message: str) -> tuple[str, str]:
        """Mesh (and, for observers, solve) the last state if no stage did, and hand it on."""
        st = self.stepper
        if self.history.booked >= len(self.history.t_all):
            return status, message  # booked already: by a failed step, or before a Ctrl-C dropped the next
        b_end = st.boundary
        solve, rate = self.rhs.solved(b_end), None
        if self.res.interrupted:
            if solve is None:
                solve, rate = self._growth_only(st.t, b_end)
        elif solve is None or solve.solution is None and self.observers:
            # Not meshed, or meshed for the fields only: the observers want the solution.
            try:
                solve = self.rhs.solve(st.t, b_end, mesh_only=not self.observers)
            except NgslimbError as exc:
                if status == "finished":
                    status, message = "failed", f"the last state could not be meshed or solved: {exc}"
                rate = self._constant_rate(b_end)
        self._notify(self.history.arrive(st.nsteps, st.t, 0.0, b_end, solve, 0.0, rate, **self._field_state(solve)))
        return status, message

    def _growth_only(self, t: float, b: Boundary):
        """(Solve or None, rate or None) of a state the user's Ctrl-C left unsolved: its growth integral
        ∫Ω S, which area_expected needs, without a Stokes solve (the user is waiting): S |Ω_h| for a
        constant S, else on the state's mesh, made as the run would have made it (one mesh)."""
        if self.physics.S_is_constant:
            return None, self._constant_rate(b)
        try:
            return self.rhs.solve(t, b, mesh_only=True), None
        except NgslimbError as exc:
            log.warning("the last state could not be meshed for its growth integral: %s", exc)
            return None, None

    def _constant_rate(self, b: Boundary) -> float | None:
        """∫Ω S = S |Ω_h| for a constant S, which needs no mesh; None otherwise."""
        return self.physics.S * self.num.symmetry.measure(b.points) if self.physics.S_is_constant else None

    def _notify(self, frame: Frame) -> None:
        for ob in self.observers:
            ob.frame(frame)


