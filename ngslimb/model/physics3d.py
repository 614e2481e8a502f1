"""The data of a bud in 3D: μ, S, γ and f as numbers or formulas in x, y, z and t.

The 3D counterpart of :class:`~ngslimb.model.physics.Physics`, kept apart so that the
planar and axisymmetric data (formulas in x, y, t and the arc length s) stay exactly as
they are. Formulas are compiled by :mod:`ngslimb.model.expressions` with the leaves
``x, y, z`` (``ngsolve.x``, ``ngsolve.y``, ``ngsolve.z``) and ``t`` (the time parameter);
there is no arc length on a surface, so γ reads the position instead. An axisymmetric
formula of the meridian plane, "…(x-1)**2 + y**2…", is the 3D one with y² + z² for y²
(r = √(y² + z²), ``ngslimb.model.symmetry``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from ..errors import ParameterError
from .expressions import Expression, compile_expression
from .physics import _components, _number

__all__ = ["Physics3D", "VARIABLES_3D"]

#: The names a 3D formula may use.
VARIABLES_3D = ("x", "y", "z", "t")


def _datum(name: str, value, time, positive: bool = False, nonnegative: bool = False):
    """A number (checked), a compiled Expression of x, y, z, t, or a CoefficientFunction (kept)."""
    import ngsolve as ng

    if isinstance(value, str):
        expr = compile_expression(value, {"x": ng.x, "y": ng.y, "z": ng.z, "t": time}, name=name)
        if not expr.is_constant:
            return expr
        value = expr.value
    if isinstance(value, ng.CoefficientFunction):
        return value
    if not isinstance(value, Real) or isinstance(value, bool):
        raise ParameterError(f"{name} must be a number or a formula in x, y, z, t, got {value!r}")
    return _number(name, value, positive=positive, nonnegative=nonnegative)  # the planar data's checks


@dataclass(frozen=True, eq=False)
class Physics3D:
    """Model data of the 3D bud: (6)–(9) with x ∈ R³.

    Parameters
    ----------
    mu : float or str
        Viscosity μ > 0 (a formula is checked at the mesh's vertices by the solver).
    S : float or str
        Growth rate, the volume source of (7); a number must be ≥ 0.
    gamma : float or str
        Surface tension γ on Γ1; a number must be > 0. A formula varies along Γ1 and
        pulls tissue to where γ is high (the tangential force ∇Γγ).
    f : sequence of three floats or str
        Body force of (6), default (0, 0, 0).
    time : ngsolve.Parameter, optional
        The time t the formulas see (the solver sets it).

    Raises
    ------
    ParameterError
        A number out of range, a formula that does not compile (naming ``physics.S`` …),
        or f without three components.
    """

    mu: object = 1.0
    S: object = 0.0
    gamma: object = 1.0
    f: object = (0.0, 0.0, 0.0)
    time: object = field(default=None, compare=False)

    def __post_init__(self):
        import ngsolve as ng

        if self.time is None:
            object.__setattr__(self, "time", ng.Parameter(0.0))
        object.__setattr__(self, "mu", _datum("physics.mu", self.mu, self.time, positive=True))
        object.__setattr__(self, "S", _datum("physics.S", self.S, self.time, nonnegative=True))
        object.__setattr__(self, "gamma", _datum("physics.gamma", self.gamma, self.time, positive=True))
        comps = _components(self.f, 3, " in 3D")
        object.__setattr__(self, "f", tuple(_datum(f"physics.f[{i}]", c, self.time) for i, c in enumerate(comps)))

    # -- what kind of data ------------------------------------------------------------
    @property
    def S_is_constant(self) -> bool:
        """Whether S is a plain number."""
        return isinstance(self.S, float)

    @property
    def gamma_is_constant(self) -> bool:
        """Whether γ is a plain number."""
        return isinstance(self.gamma, float)

    @property
    def mu_is_constant(self) -> bool:
        """Whether μ is a plain number."""
        return isinstance(self.mu, float)

    # -- as CoefficientFunctions -------------------------------------------------------
    @staticmethod
    def _cf(value):
        import ngsolve as ng

        return value.cf if isinstance(value, Expression) else ng.CoefficientFunction(value)

    def mu_cf(self):
        """μ: a number when constant, else a CoefficientFunction."""
        return self.mu if self.mu_is_constant else self._cf(self.mu)

    def S_cf(self):
        """S: a number when constant, else a CoefficientFunction."""
        return self.S if self.S_is_constant else self._cf(self.S)

    def gamma_cf(self):
        """γ: a number when constant, else a CoefficientFunction."""
        return self.gamma if self.gamma_is_constant else self._cf(self.gamma)

    def _grad(self, value):
        import ngsolve as ng

        cf = self._cf(value)
        return ng.CoefficientFunction(tuple(cf.Diff(c) for c in (ng.x, ng.y, ng.z)))

    def grad_S(self):
        """∇S (exact, symbolic), None for a constant S."""
        return None if self.S_is_constant else self._grad(self.S)

    def grad_gamma(self):
        """∇γ (exact, symbolic), None for a constant γ."""
        return None if self.gamma_is_constant else self._grad(self.gamma)

    def f_cf(self):
        """f as a vector CoefficientFunction, None where it is zero."""
        import ngsolve as ng

        if all(isinstance(c, float) and c == 0 for c in self.f):
            return None
        return ng.CoefficientFunction(tuple(self._cf(c) for c in self.f))

    # -- numpy ----------------------------------------------------------------------------
    def evaluate(self, name: str, X: np.ndarray, t: float | None = None) -> np.ndarray:
        """The datum `name` ("mu", "S" or "gamma") at the points `X` (shape (k, 3)), shape (k,)."""
        value = getattr(self, name)
        X = np.asarray(X, dtype=float)
        if isinstance(value, float):
            return np.full(len(X), value)
        if not isinstance(value, Expression):
            raise ParameterError(f"physics.{name} is a CoefficientFunction: it has no numpy values")
        t = self.time.Get() if t is None else t
        values = {k: v for k, v in zip("xyz", X.T, strict=True) if k in value.names_used}
        if "t" in value.names_used:
            values["t"] = t
        return np.broadcast_to(value.evaluate(**values), (len(X),)).astype(float)
