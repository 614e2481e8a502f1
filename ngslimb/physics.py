"""The data of the model (SPEC §1): viscosity μ, growth rate S, surface tension γ, force f.

Numbers stay numbers: a constant S needs no quadrature of ∇S and no integral for
∫Ω S dx (it is S |Ω|). S, γ and f may also be NGSolve CoefficientFunctions (of
``ngsolve.x``, ``ngsolve.y`` and the time parameter :attr:`Physics.time`); the weak
form (24) then takes ∇S by symbolic differentiation, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from .errors import ParameterError

__all__ = ["Physics"]


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _number(name: str, value, positive: bool = False, nonnegative: bool = False) -> float:
    if not _is_number(value):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    if positive and value <= 0:
        raise ParameterError(f"{name} must be positive, got {value!r}")
    if nonnegative and value < 0:
        raise ParameterError(f"{name} must be >= 0, got {value!r}")
    return value


def _is_cf(value) -> bool:
    import ngsolve

    return isinstance(value, ngsolve.CoefficientFunction)


@dataclass(frozen=True, eq=False)
class Physics:
    """Model data of (6)–(9): μ, S, γ and f.

    Parameters
    ----------
    mu : float
        Viscosity μ > 0.
    S : float or ngsolve.CoefficientFunction
        Growth rate (volume source of (7)); a number must be ≥ 0.
    gamma : float or ngsolve.CoefficientFunction
        Surface tension γ on Γ1 in (9); a number must be > 0.
    f : tuple of two floats, or a vector CoefficientFunction
        Body force of (6), default (0, 0).

    Raises
    ------
    ParameterError
        If a number is out of range or not finite, or a value is of the wrong type.
    """

    mu: float = 1.0
    S: object = 2.0
    gamma: object = 1.0
    f: object = (0.0, 0.0)
    time: object = field(default=None, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "mu", _number("physics.mu", self.mu, positive=True))
        if _is_number(self.S) or not _is_cf(self.S):
            object.__setattr__(self, "S", _number("physics.S", self.S, nonnegative=True))
        if _is_number(self.gamma) or not _is_cf(self.gamma):
            object.__setattr__(self, "gamma", _number("physics.gamma", self.gamma, positive=True))
        if not _is_cf(self.f):
            try:
                f = tuple(float(c) for c in self.f)
            except (TypeError, ValueError):
                raise ParameterError(f"physics.f must be two numbers or a CoefficientFunction, got {self.f!r}") from None
            if len(f) != 2 or not all(np.isfinite(f)):
                raise ParameterError(f"physics.f must be two finite numbers, got {self.f!r}")
            object.__setattr__(self, "f", f)
        if self.time is None:
            import ngsolve

            # The time t as seen by CoefficientFunctions; the solver sets it.
            object.__setattr__(self, "time", ngsolve.Parameter(0.0))

    @property
    def S_is_constant(self) -> bool:
        """Whether S is a plain number."""
        return _is_number(self.S)

    @property
    def f_is_zero(self) -> bool:
        """Whether the body force is the constant (0, 0)."""
        return not _is_cf(self.f) and self.f == (0.0, 0.0)

    def S_cf(self):
        """S as a CoefficientFunction."""
        import ngsolve

        return ngsolve.CoefficientFunction(self.S)

    def grad_S(self):
        """∇S as a vector CoefficientFunction, differentiated symbolically; None if S is a number."""
        if self.S_is_constant:
            return None
        import ngsolve

        return ngsolve.CoefficientFunction((self.S.Diff(ngsolve.x), self.S.Diff(ngsolve.y)))

    def f_cf(self):
        """f as a vector CoefficientFunction, None if it is zero."""
        if self.f_is_zero:
            return None
        import ngsolve

        return self.f if _is_cf(self.f) else ngsolve.CoefficientFunction(self.f)
