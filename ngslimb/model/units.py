"""The scene's units (``[units]``): what one model length and one model time are, in named units.

A scene is computed in model units, where the defaults of the numerics make sense (a bud
of size about 1, a run to t of order 1). ``[units]`` says what those are: with ``length =
100`` and ``length_unit = "µm"`` one model length is 100 µm; with ``time = 12`` and
``time_unit = "h"`` one model time is 12 h. Results are then also given in µm and h
(``summary.json``'s ``physical``, the figures' axes), observed outlines traced in µm at
stages given in hours are read in them (``output.observed``, ``ngslimb fit``), and a
parameter of a known dimension is converted: a rate such as S or ``base_rate`` in 1/h,
γ/μ (a velocity) in µm/h, a diffusivity D in µm²/h.

No NGSolve, no numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError

__all__ = ["Units", "DIMENSIONS"]

#: Dimension name → (power of length, power of time).
DIMENSIONS = {"1": (0, 0), "length": (1, 0), "area": (2, 0), "volume": (3, 0), "time": (0, 1), "rate": (0, -1),
              "velocity": (1, -1), "diffusivity": (2, -1)}

_SUPERSCRIPT = {2: "²", 3: "³"}


@dataclass(frozen=True)
class Units:
    """One model length is `length` `length_unit`, one model time `time` `time_unit`.

    Parameters
    ----------
    length, time : float
        Positive and finite (1: the model's own).
    length_unit, time_unit : str
        Their names (``"µm"``, ``"h"``); empty: no name (the model's units).

    Raises
    ------
    ParameterError
        A scale that is not a positive finite number.
    """

    length: float = 1.0
    length_unit: str = ""
    time: float = 1.0
    time_unit: str = ""

    def __post_init__(self):
        for key in ("length", "time"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ParameterError(f"units.{key} must be a positive number (one model {key} in "
                                     f"units.{key}_unit), got {v!r}")
            object.__setattr__(self, key, float(v))

    @property
    def named(self) -> bool:
        """Whether the scene names its units or scales them (else results stay in model units alone)."""
        return bool(self.length_unit or self.time_unit) or self.length != 1 or self.time != 1

    def factor(self, dimension: str) -> float:
        """What a model value of `dimension` (a key of :data:`DIMENSIONS`) is multiplied by, in the named units."""
        p, q = self._powers(dimension)
        return self.length ** p * self.time ** q

    def physical(self, value: float, dimension: str) -> float:
        """`value` (model units) in the named units."""
        return float(value) * self.factor(dimension)

    def label(self, dimension: str) -> str:
        """The unit of `dimension`: ``"µm"``, ``"µm²"``, ``"1/h"``, ``"µm/h"``; ``""`` for "1" or without names."""
        p, q = self._powers(dimension)
        L = self.length_unit or ("model length" if p else "")
        T = self.time_unit or ("model time" if q else "")
        top = f"{L}{_SUPERSCRIPT.get(p, '')}" if p > 0 else ""
        if q < 0:
            return f"{top or '1'}/{T}"
        return " ".join(s for s in (top, T if q > 0 else "") if s)

    def _powers(self, dimension: str) -> tuple[int, int]:
        try:
            return DIMENSIONS[dimension]
        except KeyError:
            raise ParameterError(f"unknown dimension {dimension!r} (known: {', '.join(DIMENSIONS)})") from None

    def to_json(self) -> dict:
        return {"length": self.length, "length_unit": self.length_unit, "time": self.time, "time_unit": self.time_unit}
