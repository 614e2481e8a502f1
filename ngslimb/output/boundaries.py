"""``boundaries.npz``: the saved boundaries of a run, written, read back and merged on resume.

The file holds ``t`` (K,), ``step`` (K,), ``points`` (K, M+1, 2) and ``npoints`` (K,):
one of the two files scripts rely on (with ``summary.json``); fields are only ever added.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..simulation.result import Result

__all__ = ["write_boundaries", "write_history", "read_boundaries", "merge_boundaries"]


def write_boundaries(res: Result, path) -> None:
    """Write ``t`` (K,), ``step`` (K,), ``points`` (K, M + 1, 2) and ``npoints`` (K,) to an .npz file.

    ``npoints[k]`` is the number of points of boundary k; it is M + 1 throughout
    unless point management changed M, and then ``points[k]`` is padded with NaN
    rows after its ``npoints[k]`` points.
    """
    npoints = res.npoints if res.npoints is not None else np.full(len(res.t), res.boundaries.shape[1])
    write_history(path, {"t": res.t, "step": res.steps, "points": res.boundaries, "npoints": npoints})


def write_history(path, history: dict) -> None:
    """Write a boundary history (the arrays of ``boundaries.npz``) beside `path`, then rename it over:
    the file is never half written, whenever the process dies."""
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, **history)
    tmp.replace(path)


def read_boundaries(path) -> dict:
    """Read an .npz written by :func:`write_boundaries` into a dict of arrays."""
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def unpad(P: np.ndarray) -> np.ndarray:
    """A saved boundary without its NaN padding rows."""
    return P[np.isfinite(P[:, 0])]


def merge_boundaries(old: dict, new: dict) -> dict:
    """Join the saved boundaries of a run and of its resumed continuation.

    Parameters
    ----------
    old, new : dict
        ``t`` (K,), ``step`` (K,), ``points`` (K, M + 1, 2) and optionally ``npoints``, as read by
        :func:`read_boundaries`; `new` starts where `old` stopped
        (the checkpoint state is in both).

    Returns
    -------
    dict
        The same keys, sorted by step, each step once. Where both hold a step,
        `old`'s state is kept, as ``diagnostics.csv`` keeps its first row of a
        step: the checkpoint is the same state in both.

    Raises
    ------
    ParameterError
        If the arrays are not boundary histories.
    """
    t_o, s_o, p_o = (np.asarray(old[k]) for k in ("t", "step", "points"))
    t_n, s_n, p_n = (np.asarray(new[k]) for k in ("t", "step", "points"))
    if p_o.shape[2:] != p_n.shape[2:] or p_o.ndim != 3 or p_n.ndim != 3:
        raise ParameterError(f"cannot merge boundaries of shapes {p_o.shape[1:]} and {p_n.shape[1:]}")
    n_o = np.asarray(old.get("npoints", np.full(len(t_o), p_o.shape[1])))
    n_n = np.asarray(new.get("npoints", np.full(len(t_n), p_n.shape[1])))
    width = max(p_o.shape[1], p_n.shape[1])  # point management may change M: pad with NaN

    def padded(p):
        return p if p.shape[1] == width else np.concatenate(
            [p, np.full((len(p), width - p.shape[1], 2), np.nan)], axis=1)

    keep = ~np.isin(s_n, s_o)
    t = np.concatenate([t_o, t_n[keep]])
    step = np.concatenate([s_o, s_n[keep]])
    points = np.concatenate([padded(p_o), padded(p_n)[keep]])
    npoints = np.concatenate([n_o, n_n[keep]])
    order = np.argsort(step, kind="stable")
    return {"t": t[order].astype(float), "step": step[order].astype(int), "points": points[order],
            "npoints": npoints[order].astype(int)}
