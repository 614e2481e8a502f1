"""A run against observed outlines: how far, on average, at most, and where along the outline.

An observed outline is a traced polyline of the bud's Γ1 (its ends on the body wall), as
read by ``ngslimb.curve.shapes.points``; it is compared with the run's boundary at the
same time (``output.times`` puts a state there exactly, ``Result.boundary_at_time``).

The distance is symmetric and point to curve: the observed polyline and the run's smooth
curve (the quintic spline through its points, :func:`ngslimb.verify.distance.curve_samples`)
are each sampled at equal arc length, and each sample's distance to the other curve is
taken. ``mean`` is the mean over both sets of samples, ``max`` the larger one-sided
maximum (the Hausdorff distance). ``s`` and ``d`` give, along the observed outline (s from
0 at its bottom end to 1 at its top), the distance of each of its samples to the run: where
the run misses.

numpy/scipy only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..curve.shapes import move_rigidly
from ..curve.staged import ObservedOutlines
from ..errors import NgslimbError, ParameterError
from .distance import curve_samples, to_polyline

__all__ = ["OutlineDistance", "outline_distance", "compare", "as_outlines", "rigid_modes", "move_rigidly",
           "register", "SavedStates"]

#: Samples per curve: the traced outline's polyline and the run's spline.
N_COMPARE = 2000


@dataclass(frozen=True)
class OutlineDistance:
    """How far a run's boundary is from an observed outline.

    Attributes
    ----------
    t : float
        The time compared at (NaN where not given).
    mean, max : float
        The symmetric mean and the Hausdorff distance, in the units of the points.
    s, d : ndarray, shape (n,)
        Along the observed outline (s: arc length fraction, 0 at its bottom end): the
        distance of each sample to the run's curve.
    signed : ndarray, shape (n,)
        The same with a sign: positive where the observed outline lies outside the run's
        bud, negative inside (what a least-squares fit takes: tracing noise averages out).
    motion : tuple or None
        ``(dx, dy, angle)``: the rigid motion the outline was compared after (:func:`register`), or None.
    """

    t: float
    mean: float
    max: float
    s: np.ndarray
    d: np.ndarray
    signed: np.ndarray = None
    motion: tuple | None = None

    def to_json(self) -> dict:
        """``t``, ``mean``, ``max`` and ``worst_s`` (where along the outline the run misses most); with a motion,
        ``registration`` (``dx``, ``dy``, ``angle_deg``)."""
        out = {"t": self.t, "mean": self.mean, "max": self.max, "worst_s": float(self.s[np.argmax(self.d)])}
        if self.motion is not None:
            dx, dy, a = self.motion
            out["registration"] = {"dx": float(dx), "dy": float(dy), "angle_deg": float(np.degrees(a))}
        return out


def _along(P: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n points at equal arc length along the polyline P, and their arc length fractions."""
    L = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    s = np.linspace(0.0, 1.0, n)
    return np.c_[np.interp(s * L[-1], L, P[:, 0]), np.interp(s * L[-1], L, P[:, 1])], s


def outline_distance(simulated, observed, t: float = np.nan, n: int = N_COMPARE) -> OutlineDistance:
    """The symmetric point-to-curve distance of a run's boundary from an observed outline (module docstring).

    Parameters
    ----------
    simulated : array_like, shape (M + 1, 2)
        The run's points A0…AM at the observed time.
    observed : array_like, shape (k, 2)
        The traced outline, bottom end first, at least 2 points, finite.
    t : float, optional
        The time, carried into the result.
    n : int
        Samples along the observed outline (the run's curve is sampled at least as densely,
        :data:`N_COMPARE`).

    Raises
    ------
    ParameterError
        For an observed outline that is not an (k, 2) array of finite points, k ≥ 2.
    """
    Q = np.asarray(observed, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != 2 or len(Q) < 2 or not np.isfinite(Q).all():
        raise ParameterError(f"an observed outline must be finite points of shape (k, 2), k >= 2; got shape "
                             f"{Q.shape}" + ("" if np.isfinite(Q).all() else " with non-finite points"))
    X, s = _along(Q, n)
    # The run's curve densely, whatever n: a chord of its samples is off the curve by its sagitta.
    Y = curve_samples(np.asarray(simulated, dtype=float), max(n, N_COMPARE))
    d_obs, d_sim = to_polyline(X, Y), to_polyline(Y, _along(Q, 4 * n)[0])
    return OutlineDistance(t=float(t), mean=float(0.5 * (d_obs.mean() + d_sim.mean())),
                           max=float(max(d_obs.max(), d_sim.max())), s=s, d=d_obs, signed=_side(X, Y) * d_obs)


def rigid_modes(observed, n: int) -> np.ndarray:
    """How the signed distances of :func:`outline_distance` (its `n` samples) change under a small rigid
    motion of the observed outline: columns for a shift in x, in y and a turn (per radian) about the
    middle of its base chord, shape (n, 3): the first order of ``ngslimb.curve.shapes.move_rigidly``.

    To first order a sample moved by u changes its signed distance by ν·u, ν the outline's
    outward normal there (the signed distance is positive outside the run's bud).
    """
    Q = np.asarray(observed, dtype=float)
    X, _ = _along(Q, n)
    T = np.gradient(X, axis=0)
    T /= np.maximum(np.linalg.norm(T, axis=1), 1e-300)[:, None]
    nu = np.c_[T[:, 1], -T[:, 0]]  # right of the tangent: outward for Γ1 running up from its bottom end
    c = 0.5 * (Q[0] + Q[-1])
    turn = -nu[:, 0] * (X[:, 1] - c[1]) + nu[:, 1] * (X[:, 0] - c[0])
    return np.c_[nu, turn]


def _side(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """+1 for the points X right of the polyline Y at their nearest segment (outside a Γ1 that runs
    counter-clockwise, from its bottom end up), −1 left of it (inside)."""
    A, D = Y[:-1], np.diff(Y, axis=0)
    rel = X[:, None, :] - A[None]
    u = np.clip(np.einsum("nkj,kj->nk", rel, D) / np.einsum("kj,kj->k", D, D), 0.0, 1.0)
    off = rel - u[..., None] * D[None]
    k = np.argmin(np.einsum("nkj,nkj->nk", off, off), axis=1)
    cross = D[k, 0] * rel[np.arange(len(X)), k, 1] - D[k, 1] * rel[np.arange(len(X)), k, 0]
    return np.where(cross > 0, -1.0, 1.0)


def as_outlines(observed) -> dict[float, list[np.ndarray]]:
    """Observed outlines as ``{t: [outline, ...]}`` in time order, from ``ObservedOutlines`` (``read_outlines``)
    or a mapping of time to one outline (an array of shape (k, 2)) or several (a list, or an array (n, k, 2))."""
    given = observed.outlines if isinstance(observed, ObservedOutlines) else observed
    def several(o) -> bool:
        return isinstance(o, (list, tuple)) or (isinstance(o, np.ndarray) and o.ndim == 3)

    return {float(t): [np.asarray(q, dtype=float) for q in (o if several(o) else [o])]
            for t, o in sorted(given.items())}


class SavedStates:
    """Boundaries by time (a mapping t → points A0…AM), read as :func:`compare` reads a Result's."""

    def __init__(self, by_time: dict):
        self.by_time = by_time

    def boundary_at_time(self, t: float) -> np.ndarray:
        try:
            return self.by_time[t]
        except KeyError:
            raise NgslimbError(f"no state saved at t = {t!r}") from None


def register(simulated, observed, n: int = 200, iterations: int = 4) -> tuple:
    """The small rigid motion ``(dx, dy, angle)`` that brings an observed outline closest to a run's
    boundary (least squares of the signed distances, by Gauss–Newton on :func:`rigid_modes`)."""
    motion = np.zeros(3)
    for _ in range(iterations):
        moved = move_rigidly(observed, motion)
        r = outline_distance(simulated, moved, n=n).signed
        step = -np.linalg.lstsq(rigid_modes(moved, n), r, rcond=None)[0]
        motion = motion + step
        if np.abs(step).max() < 1e-12:
            break
    return tuple(float(v) for v in motion)


def compare(result, observed, register_outlines: bool = False) -> list[OutlineDistance]:
    """A run against observed outlines at their times.

    Parameters
    ----------
    result : Result
        A run that saved its state at every observed time (``output.times``).
    observed : ObservedOutlines, or mapping of float to array or list of arrays
        Observed time → one outline, or several (individual embryos at that stage): :func:`as_outlines`.
    register_outlines : bool
        Compare each outline in the place that fits the run best (:func:`register`): its shape alone,
        not where its traced ends put it (what ``nl.fit`` does by default).

    Returns
    -------
    list of OutlineDistance
        One per outline, in time order (several per time where given).

    Raises
    ------
    NgslimbError
        For an observed time the run did not save (set ``output.times`` to the observed times).
    """
    out = []
    for t, outlines in as_outlines(observed).items():
        try:
            P = result.boundary_at_time(t)
        except NgslimbError as exc:
            raise NgslimbError(f"observed at t = {t:g}: {exc}; set output.times to the observed times") from None
        for Q in outlines:
            if register_outlines:
                m = register(P, Q)
                out.append(replace(outline_distance(P, move_rigidly(Q, m), t=t), motion=m))
            else:
                out.append(outline_distance(P, Q, t=t))
    return out
