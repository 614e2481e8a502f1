"""Checkpoints: the state a stopped run goes on from (``ngslimb run --resume DIR``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..simulation.observers import Checkpoint, Frame, Observer

__all__ = ["Checkpointer", "read_checkpoint", "write_checkpoint", "FILENAME"]

FILENAME = "checkpoint.npz"


def write_checkpoint(cp: Checkpoint, path) -> None:
    """Write a Checkpoint to an .npz file (atomically: a crash never leaves half a file); a run's
    fields as their mesh (``field_points``, ``field_triangles``), ``field_values`` (nv, k) and totals."""
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    extra = {}
    if cp.fields is not None:
        names = list(cp.fields["values"])
        extra = {"field_names": np.array(names), "field_points": cp.fields["points"],
                 "field_triangles": cp.fields["triangles"],
                 "field_values": np.stack([cp.fields["values"][k] for k in names], axis=1),
                 "field_totals": np.array([cp.fields["totals"][k] for k in names])}
    np.savez(tmp, step=cp.step, t=cp.t, points=cp.points, area_expected=cp.area_expected, area0=cp.area0, **extra)
    tmp.replace(path)


def read_checkpoint(path) -> Checkpoint:
    """Read a Checkpoint written by :func:`write_checkpoint`."""
    try:
        with np.load(path) as f:
            fields = None
            if "field_names" in f:
                names = [str(k) for k in f["field_names"]]
                V, tot = np.array(f["field_values"]), np.array(f["field_totals"])
                fields = {"points": np.array(f["field_points"]), "triangles": np.array(f["field_triangles"]),
                          "values": {k: V[:, i] for i, k in enumerate(names)},
                          "totals": {k: float(tot[i]) for i, k in enumerate(names)}}
            return Checkpoint(int(f["step"]), float(f["t"]), np.array(f["points"]), float(f["area_expected"]),
                              float(f["area0"]), fields)
    except (OSError, KeyError, ValueError) as exc:
        raise ParameterError(f"{path}: not a checkpoint of ngslimb ({exc})") from None


class Checkpointer(Observer):
    """Keeps ``DIR/checkpoint.npz`` up to date: every `every` steps and at the end."""

    def __init__(self, out_dir, every: int = 100):
        self.path = Path(out_dir) / FILENAME
        self.every = max(1, int(every))
        self._area0 = None

    def start(self, scene, checkpoint) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._area0 = checkpoint.area0 if checkpoint is not None else None

    def frame(self, f: Frame) -> None:
        if self._area0 is None:
            self._area0 = f.area
        if f.step % self.every == 0 and f.dt != 0:
            write_checkpoint(Checkpoint(f.step, f.t, f.boundary.points, f.area_expected, self._area0,
                                        f.field_snapshot), self.path)

    def finish(self, result) -> None:
        if getattr(result, "checkpoint", None) is None:
            return  # a run without a state to resume (a bud in three dimensions)
        write_checkpoint(result.checkpoint, self.path)
