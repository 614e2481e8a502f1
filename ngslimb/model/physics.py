"""The data of the model (SPEC §1): viscosity μ, growth rate S, surface tension γ, force f.

Numbers stay numbers: a constant S needs no quadrature of ∇S and no integral for
∫Ω S dx (it is S |Ω|). Otherwise each of S, γ and the components of f may be

- a formula (a string, compiled safely by :mod:`ngslimb.model.expressions`) in ``x, y, t``,
  and for γ also ``s``, the normalised arc length along Γ1 (0 at A0, 1 at AM);
- a callable ``S(x, y, t)``, ``gamma(x, y, t, s)``, ``f(x, y, t)`` that NGSolve
  CoefficientFunctions are passed to (arithmetic and ``ngsolve`` functions work);
- an NGSolve CoefficientFunction of ``ngsolve.x``, ``ngsolve.y`` and the time
  parameter :attr:`Physics.time`.

The (μ/3)∇S term of (24) is the exact derivative: symbolic differentiation of S.

Fields (``ngslimb.fem.fields``): S, γ, f and μ may also read the named concentrations of
the run (``S = "0.5 + 2*fgf/(0.1 + fgf)"``). Their values on a mesh come from the run's
field set (:meth:`Physics.attach`); the solver binds them to each mesh it solves on
(:meth:`Physics.bind`), and ∇S follows the chain rule ∂S/∂x + Σ_k (∂S/∂c_k) ∇c_k.
Data that read no field are compiled once, as without fields.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from ..errors import ParameterError
from .expressions import Expression, check_formula, compile_expression

__all__ = ["Physics", "check_physics", "PhysicsInfo", "resorption"]


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _number(name: str, value, positive: bool = False, nonnegative: bool = False) -> float:
    if not _is_number(value):
        raise ParameterError(f"{name} must be a number, a formula or a function, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    if positive and value <= 0:
        raise ParameterError(f"{name} must be positive, got {value!r}")
    if nonnegative and value < 0:
        raise ParameterError(f"{name} must be >= 0, got {value!r} (a constant S < 0 resorbs the whole bud; a "
                             "formula may be negative where tissue is resorbed)")
    return value


@dataclass(frozen=True)
class PhysicsInfo:
    """What the numerics need to know of the data, found without NGSolve (:func:`check_physics`)."""

    S_is_constant: bool
    gamma_uses_s: bool
    fields_read: frozenset = frozenset()  # the field names that S, γ, f or μ read


def _check_datum(name: str, value, variables: tuple[str, ...], **checks) -> frozenset:
    """The variables a scene datum (a number or a formula) uses; ParameterError if it is not valid."""

    if isinstance(value, str):
        formula = check_formula(value, variables, name=name)
        if formula.is_constant:
            _number(name, formula.value, **checks)
        return formula.names_used
    _number(name, value, **checks)
    return frozenset()


def resorption(S, points, t_values, fields: tuple = (), coordinates: tuple = ("x", "y")) -> str | None:
    """Where a formula S is negative (tissue resorbed) on Ω(0) and its boundary, at the times `t_values`:
    a line saying how negative and where, or None (a number, a formula reading fields, or S ≥ 0 there).

    Ω(0) is sampled on a 41 × 41 grid over Γ1(0)'s bounding box, the points inside the polygon A0…AM
    closed along the axis, and on the points themselves. A negative S is allowed (the bud loses
    area there, (1)); the line is for a sign the user may not have meant. `fields`: the names a
    formula may read besides x, y, t (one that does is not sampled).
    """
    if not isinstance(S, str):
        return None
    formula = check_formula(S, tuple(coordinates) + ("t",) + tuple(fields), name="physics.S")
    if formula.is_constant or not formula.names_used <= {"x", "y", "t"}:
        return None
    P = np.asarray(points, dtype=float)
    X, Y = np.meshgrid(np.linspace(0, P[:, 0].max(), 41), np.linspace(P[:, 1].min(), P[:, 1].max(), 41))
    inside = _inside(P, X.ravel(), Y.ravel())
    x, y = np.r_[X.ravel()[inside], P[:, 0]], np.r_[Y.ravel()[inside], P[:, 1]]
    worst = None
    for t in t_values:
        values = np.broadcast_to(formula.evaluate(**{k: v for k, v in {"x": x, "y": y, "t": t}.items()
                                                     if k in formula.names_used}), x.shape)
        if not np.isfinite(values).any():
            continue  # S not finite there: the run says so (ngslimb.fem.stokes)
        k = int(np.nanargmin(np.where(np.isfinite(values), values, np.nan)))
        if values[k] < 0 and (worst is None or values[k] < worst[0]):
            worst = (float(values[k]), x[k], y[k], t)
    if worst is None:
        return None
    v, xk, yk, t = worst
    return (f"physics.S is negative in Ω (down to {v:.3g} at ({xk:.3g}, {yk:.3g}), t = {t:g}): tissue is resorbed "
            "there and the bud loses area; S >= 0 everywhere is growth alone")


def _inside(P: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points (x, y) inside the polygon P closed back to its first point (even-odd rule)."""
    Q = np.vstack([P, P[:1]])
    a, b = Q[:-1], Q[1:]
    inside = np.zeros(x.shape, dtype=bool)
    for (x0, y0), (x1, y1) in zip(a, b, strict=True):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def check_physics(mu, S, gamma, f, fields: tuple = (), coordinates: tuple = ("x", "y")) -> PhysicsInfo:
    """Check a scene's physics section (numbers and formulas) without building anything.

    μ > 0; S ≥ 0 and γ > 0 where they are numbers (or formulas without variables);
    every formula compiles (``ngslimb.model.expressions``) and may read the names in `fields`
    (the run's field names). NGSolve is not imported. `coordinates`: the space's, ``("x",
    "y", "z")`` for a bud in three dimensions (whose γ has no arc length s).

    Raises
    ------
    ParameterError
        Naming ``physics.mu``, ``physics.S``, ``physics.gamma`` or ``physics.f[i]``.
    """
    fields = tuple(fields)
    space = tuple(coordinates) + ("t",)
    arc = ("s",) if "z" not in coordinates else ()
    used = _check_datum("physics.mu", mu, space + fields, positive=True)
    used_S = _check_datum("physics.S", S, space + fields, nonnegative=True)
    used_gamma = _check_datum("physics.gamma", gamma, space + arc + fields, positive=True)
    used = used | used_S | used_gamma
    for i, c in enumerate(f):
        used = used | _check_datum(f"physics.f[{i}]", c, space + fields)
    return PhysicsInfo(S_is_constant=not used_S, gamma_uses_s="s" in used_gamma,
                       fields_read=frozenset(used) & frozenset(fields))


def _components(f, n: int, where: str = "") -> list:
    """The n components of ``physics.f`` as a list; ParameterError naming the key otherwise."""
    try:
        comps = list(f)
    except TypeError:
        comps = None
    if comps is None or len(comps) != n:
        raise ParameterError(f"physics.f must have {('two', 'three')[n - 2]} components{where}, got {f!r}")
    return comps


def _is_cf(value) -> bool:
    import ngsolve

    return isinstance(value, ngsolve.CoefficientFunction)


def _datum(name: str, value, variables: tuple[str, ...], time, fields: tuple = (), **checks):
    """Normalise one datum: a float, a compiled Expression, a CF, or a callable (kept)."""
    if isinstance(value, str):
        import ngsolve

        leaves = {"x": ngsolve.x, "y": ngsolve.y, "t": time}
        if "s" in variables:
            leaves["s"] = ngsolve.CoefficientFunction(0.0)  # stand-in; the real s is per mesh
        for k in fields:  # stand-ins; the real values are bound per mesh (Physics.bind)
            leaves[k] = ngsolve.CoefficientFunction(0.0)
        expr = compile_expression(value, leaves, name=name)
        return _number(name, expr.value, **checks) if expr.is_constant else expr
    if _is_number(value):
        return _number(name, value, **checks)
    if callable(value) and not _is_cf(value):
        return value
    if _is_cf(value):
        return value
    raise ParameterError(f"{name} must be a number, a formula or a function, got {value!r}")


@dataclass(frozen=True, eq=False)
class Physics:
    """Model data of (6)–(9): μ, S, γ and f.

    Parameters
    ----------
    mu : float, str, callable or ngsolve.CoefficientFunction
        Viscosity μ > 0: a constant (the paper's), or a formula in x, y, t and the
        fields. A variable μ enters (21) and (24) pointwise (see ``StokesSolver``).
    S : float, str, callable or ngsolve.CoefficientFunction
        Growth rate, the volume source of (7); a number must be ≥ 0.
    gamma : float, str, callable or ngsolve.CoefficientFunction
        Surface tension γ on Γ1 in (9); a number must be > 0. Formulas and callables
        may use ``s`` (normalised arc length along Γ1).
    f : pair of (float, str or callable), or a vector CoefficientFunction
        Body force of (6), default (0, 0).
    time : ngsolve.Parameter, optional
        The time t that formulas and CoefficientFunctions see; the solver sets it.
        Pass your own when you build CoefficientFunctions of t yourself.
    fields : tuple of str
        Names of the run's fields that formulas may read (default none).
    body_wall : str
        The condition on the body wall Γ2: "slip" (the paper's (10), default) or
        "attached" (a key of ``ngslimb.fem.body_wall.BODY_WALLS``).
    base_rate : float
        The rate r at which an attached base grows along the wall, v2 = r (y − y_m) on Γ2
        (1/time; 0: held fixed).

    Raises
    ------
    ParameterError
        If a number is out of range or not finite, a formula does not compile, or
        a value has the wrong type.
    """

    mu: float = 1.0
    S: object = 2.0
    gamma: object = 1.0
    f: object = (0.0, 0.0)
    time: object = field(default=None, compare=False)
    fields: tuple = ()
    body_wall: str = "slip"
    base_rate: float = 0.0

    def __post_init__(self):
        if self.time is None:
            import ngsolve

            object.__setattr__(self, "time", ngsolve.Parameter(0.0))
        fl = tuple(self.fields)
        object.__setattr__(self, "fields", fl)
        object.__setattr__(self, "base_rate", _number("physics.base_rate", self.base_rate))
        # The field values on the mesh being solved (bind) and where they come from (attach).
        object.__setattr__(self, "_bound", {"version": 0, "values": {}, "source": None, "cache": {}})
        if _is_number(self.mu):
            object.__setattr__(self, "mu", _number("physics.mu", self.mu, positive=True))
        else:
            object.__setattr__(self, "mu", _datum("physics.mu", self.mu, ("x", "y", "t"), self.time, fl, positive=True))
        object.__setattr__(self, "S", _datum("physics.S", self.S, ("x", "y", "t"), self.time, fl, nonnegative=True))
        object.__setattr__(
            self, "gamma", _datum("physics.gamma", self.gamma, ("x", "y", "t", "s"), self.time, fl, positive=True)
        )
        if not _is_cf(self.f):
            comps = _components(self.f, 2)
            f = tuple(_datum(f"physics.f[{i}]", c, ("x", "y", "t"), self.time, fl) for i, c in enumerate(comps))
            object.__setattr__(self, "f", f)

    # -- fields ---------------------------------------------------------------------------
    def _reads(self, value) -> frozenset:
        return value.names_used & set(self.fields) if isinstance(value, Expression) else frozenset()

    @property
    def fields_read(self) -> frozenset:
        """The field names that μ, S, γ or f read (empty: the Stokes step never looks at a field)."""
        data = (self.mu, self.S, self.gamma) + (self.f if isinstance(self.f, tuple) else ())
        return frozenset().union(*(self._reads(d) for d in data))

    @property
    def data_version(self) -> int:
        """Changes whenever other field values are bound (`bind`): a form built on the data is stale then."""
        return self._bound["version"]

    @property
    def mu_is_constant(self) -> bool:
        """Whether μ is a plain number (the paper's)."""
        return _is_number(self.mu)

    def attach(self, source) -> None:
        """Take field values from `source`: ``source.values_on(domain) -> {name: GridFunction}``."""
        self._bound["source"] = source

    def bind(self, domain) -> None:
        """Bind the fields' values on `domain`'s mesh to the data that read them (before a solve or integral)."""
        if not self.fields_read:
            return
        source = self._bound["source"]
        if source is None:
            raise ParameterError("the physics reads fields " + ", ".join(sorted(self.fields_read))
                                 + " but no field values are attached (Physics.attach)")
        values = source.values_on(domain)
        if values is not self._bound["values"]:
            self._bound.update(values=values, version=self._bound["version"] + 1, cache={})

    def _field_leaves(self) -> dict:
        values = self._bound["values"]
        missing = [k for k in self.fields if k not in values]
        if missing:
            raise ParameterError(f"no values bound for the fields {', '.join(missing)} (Physics.bind)")
        return {k: values[k] for k in self.fields}

    def _compiled(self, value, s=None):
        """`value` (an Expression reading fields) compiled with the bound field values (cached per binding)."""
        import ngsolve

        key = (id(value), None if s is None else id(s))
        cache = self._bound["cache"]
        if key not in cache:
            leaves = {"x": ngsolve.x, "y": ngsolve.y, "t": self.time, **self._field_leaves()}
            if "s" in value.names_used:
                leaves["s"] = s if s is not None else ngsolve.CoefficientFunction(0.0)
            cache[key] = compile_expression(value.text, leaves, name=value.name).cf
        return cache[key]

    def mu_cf(self):
        """μ as a number (constant) or a CoefficientFunction."""
        if _is_number(self.mu):
            return self.mu
        return self._cf(self.mu)

    # -- what kind of data ------------------------------------------------------------
    @property
    def gamma_is_constant(self) -> bool:
        """Whether γ is a plain number."""
        return _is_number(self.gamma)

    @property
    def S_is_constant(self) -> bool:
        """Whether S is a plain number."""
        return _is_number(self.S)

    @property
    def f_is_zero(self) -> bool:
        """Whether the body force is the constant (0, 0)."""
        return isinstance(self.f, tuple) and all(_is_number(c) and c == 0 for c in self.f)

    @property
    def gamma_uses_s(self) -> bool:
        """Whether γ depends on the arc length s (it then needs a per-mesh s)."""

        g = self.gamma
        return (isinstance(g, Expression) and "s" in g.names_used) or (callable(g) and not _is_cf(g))

    # -- as CoefficientFunctions ----------------------------------------------------------
    def _cf(self, value, s=None):
        import ngsolve

        if _is_number(value) or _is_cf(value):
            return ngsolve.CoefficientFunction(value)
        if isinstance(value, Expression):
            if self._reads(value):
                return self._compiled(value, s)
            if s is not None and "s" in value.names_used:
                leaves = {"x": ngsolve.x, "y": ngsolve.y, "t": self.time, "s": s}
                return compile_expression(value.text, leaves, name=value.name).cf
            return value.cf
        args = (ngsolve.x, ngsolve.y, self.time) + ((s,) if s is not None else ())
        return ngsolve.CoefficientFunction(value(*args))

    def S_cf(self):
        """S as a CoefficientFunction."""
        return self._cf(self.S)

    def gamma_cf(self, s=None):
        """γ as a CoefficientFunction (a number when constant); `s` is the arc-length CF on Γ1."""
        if _is_number(self.gamma):
            return self.gamma
        if s is None and self.gamma_uses_s:
            raise ParameterError("physics.gamma depends on s: pass the arc length on Γ1")
        return self._cf(self.gamma, s)

    def grad_S(self):
        """∇S as a vector CoefficientFunction, exact (symbolic); None if S is a number."""
        if self.S_is_constant:
            return None
        import ngsolve

        if isinstance(self.S, Expression) and self._reads(self.S):
            # Chain rule: the field GridFunctions are leaves of S, so ∂S/∂x misses them.
            S = self.S_cf()
            grad = ngsolve.CoefficientFunction((S.Diff(ngsolve.x), S.Diff(ngsolve.y)))
            for k, c in self._field_leaves().items():
                if k in self.S.names_used:
                    grad = grad + S.Diff(c) * ngsolve.Grad(c)
            return grad
        if isinstance(self.S, Expression):
            return self.S.grad()
        S = self.S_cf()
        return ngsolve.CoefficientFunction((S.Diff(ngsolve.x), S.Diff(ngsolve.y)))

    def f_cf(self):
        """f as a vector CoefficientFunction, None if it is zero."""
        if self.f_is_zero:
            return None
        import ngsolve

        if _is_cf(self.f):
            return self.f
        return ngsolve.CoefficientFunction(tuple(self._cf(c) for c in self.f))
