"""Progress of a run, wherever it is watched: a terminal, a notebook, or a log.

:class:`ProgressBar` is an Observer. On a terminal or in a Jupyter notebook (whose
output area renders a carriage return as an update of the line) it redraws one line,
at most ten times a second; anywhere else (stderr sent to a file, a batch job) it
writes one line every 10 % of the run or every 30 s, whichever comes first, so a log
shows the run moving without filling up.
"""

from __future__ import annotations

import sys
import time

from ..simulation.observers import Frame, Observer

__all__ = ["ProgressBar", "interactive"]


def interactive(stream) -> bool:
    """Whether `stream` shows a line redrawn with a carriage return (a terminal, a notebook)."""
    if getattr(stream, "isatty", lambda: False)():
        return True
    # ipykernel's OutStream: the notebook's output area.
    return type(stream).__module__.split(".")[0] == "ipykernel"


class ProgressBar(Observer):
    """``[#####-----]  45%  t = 0.081  dt = 1e-04  area = 3.1  vertices = 310``.

    The last state of a run takes no step and may have no mesh (a run the user interrupted): its
    line shows the last step size taken and the last mesh size met.

    Parameters
    ----------
    t_end : float
        Final time of the run (100 %).
    stream : file, optional
        Where to write (default ``sys.stderr``).
    width : int
        Characters of the bar.
    live : bool, optional
        Redraw one line (default: when `stream` is a terminal or a notebook), else
        write a line every 10 % or 30 s.
    measure : str
        What |Ω| is called: "area", or "volume" for a bud of revolution.
    """

    #: Seconds between lines when not live.
    every_seconds = 30.0

    def __init__(self, t_end: float, stream=None, width: int = 30, live: bool | None = None, measure: str = "area"):
        self.t_end = t_end
        self.measure = measure
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.live = interactive(self.stream) if live is None else bool(live)
        self._last = 0.0
        self._decile = -1
        self._dt = self._nv = None  # the last step size and mesh size met

    def _due(self, f: Frame, frac: float, now: float) -> bool:
        if f.dt == 0:  # the last state
            return True
        if self.live:
            return now - self._last >= 0.1
        return int(10 * frac) > self._decile or now - self._last >= self.every_seconds

    def frame(self, f: Frame) -> None:
        now = time.monotonic()
        if f.dt != 0:
            self._dt = f.dt
        if f.domain is not None:
            self._nv = f.domain.nv
        frac = min(max(f.t / self.t_end, 0.0), 1.0)
        if not self._due(f, frac, now):
            return
        self._last, self._decile = now, int(10 * frac)
        n = int(round(frac * self.width))
        dt = "-" if self._dt is None else f"{self._dt:.2g}"
        nv = "-" if self._nv is None else self._nv
        line = (f"[{'#' * n}{'-' * (self.width - n)}] {100 * frac:5.1f}%  t = {f.t:.4g}  dt = {dt}  "
                f"{self.measure} = {f.area:.5g}  vertices = {nv}")
        self.stream.write(f"\r{line}   " if self.live else f"{line}\n")
        self.stream.flush()

    def finish(self, result) -> None:
        if self.live:
            self.stream.write("\n")
            self.stream.flush()
