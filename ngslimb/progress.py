"""A progress line for long runs on a terminal (stderr), as an Observer of the run."""

from __future__ import annotations

import sys
import time

from .observers import Frame, Observer

__all__ = ["ProgressBar"]


class ProgressBar(Observer):
    """``[#####-----]  45%  t = 0.081  dt = 1e-04  area = 3.1  vertices = 310``, redrawn ≤ 10×/s.

    Parameters
    ----------
    t_end : float
        Final time of the run (100 %).
    stream : file, optional
        Where to draw (default ``sys.stderr``).
    width : int
        Characters of the bar.
    """

    def __init__(self, t_end: float, stream=None, width: int = 30):
        self.t_end = t_end
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self._last = 0.0

    def frame(self, f: Frame) -> None:
        now = time.monotonic()
        if f.dt != 0 and now - self._last < 0.1:
            return
        self._last = now
        frac = min(max(f.t / self.t_end, 0.0), 1.0)
        n = int(round(frac * self.width))
        nv = f.domain.nv if f.domain is not None else "-"
        self.stream.write(
            f"\r[{'#' * n}{'-' * (self.width - n)}] {100 * frac:5.1f}%  t = {f.t:.4g}  dt = {f.dt:.2g}  "
            f"area = {f.area:.5g}  vertices = {nv}   "
        )
        self.stream.flush()

    def finish(self, result) -> None:
        self.stream.write("\n")
        self.stream.flush()
