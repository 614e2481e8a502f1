"""Safe compiler of user formulas (scene files, ``--set physics.S=...``) into CoefficientFunctions.

A formula such as ``"2*(1+x)*exp(-y**2)"`` is parsed with :mod:`ast` and checked
against a whitelist: numbers, the caller's variables (``x``, ``y``, ``t``, ``s``, ...),
the constants ``pi`` and ``e``, unary ``+``/``-``, binary ``+ - * / **`` and calls
of the functions in :data:`FUNCTIONS`. Nothing is ever passed to ``eval``; anything
else is a :class:`~ngslimb.errors.ParameterError` naming the parameter and the
offending piece.

The checked tree is turned into three things: an NGSolve CoefficientFunction
(whose ``Diff`` gives ∇S exactly for the weak form (24)), a numpy evaluator (for
tests and for boundary points without NGSolve) and, for formulas without
variables, a Python float.
"""

from __future__ import annotations

import ast
import keyword
import math
from dataclasses import dataclass, field
from numbers import Real
from typing import Callable, Mapping, NamedTuple

import numpy as np

from ..errors import ParameterError

__all__ = ["Expression", "Formula", "compile_expression", "check_formula", "FUNCTIONS", "CONSTANTS"]

# Far longer than any real formula; a cap keeps error messages and tree walks small
# (a RecursionError below it is still reported as a ParameterError).
MAX_LENGTH = 2000


def _quoted(text: str, limit: int = 80) -> str:
    """repr of a formula for a message, shortened so the message stays readable."""
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


class _Function(NamedTuple):
    """One whitelisted function: arity and its three implementations."""

    nargs: int
    math: Callable  # floats -> float, for constant folding
    numpy: Callable  # arrays -> array, for Expression.evaluate
    ngsolve: Callable  # (ngsolve module, *CFs) -> CF


def _cf_abs(ng, u):
    # IfPos instead of ngsolve.Norm: Norm's derivative is u/|u|, NaN at u = 0.
    return ng.IfPos(u, u, -u)


def _cf_tanh(ng, u):
    # NGSolve has no tanh. sinh/cosh overflow for |u| > 710; exp(-2|u|) ≤ 1 never
    # does, and Diff of this form stays finite for any u.
    decay = ng.exp(-2 * _cf_abs(ng, u))
    magnitude = (1 - decay) / (1 + decay)
    return ng.IfPos(u, magnitude, -magnitude)


#: Whitelisted functions, by the name a formula calls them with.
FUNCTIONS: dict[str, _Function] = {
    "sin": _Function(1, math.sin, np.sin, lambda ng, u: ng.sin(u)),
    "cos": _Function(1, math.cos, np.cos, lambda ng, u: ng.cos(u)),
    "tan": _Function(1, math.tan, np.tan, lambda ng, u: ng.tan(u)),
    "exp": _Function(1, math.exp, np.exp, lambda ng, u: ng.exp(u)),
    "log": _Function(1, math.log, np.log, lambda ng, u: ng.log(u)),
    "sqrt": _Function(1, math.sqrt, np.sqrt, lambda ng, u: ng.sqrt(u)),
    "abs": _Function(1, abs, np.abs, _cf_abs),
    "tanh": _Function(1, math.tanh, np.tanh, _cf_tanh),
    "sinh": _Function(1, math.sinh, np.sinh, lambda ng, u: ng.sinh(u)),
    "cosh": _Function(1, math.cosh, np.cosh, lambda ng, u: ng.cosh(u)),
    "atan": _Function(1, math.atan, np.arctan, lambda ng, u: ng.atan(u)),
    "asin": _Function(1, math.asin, np.arcsin, lambda ng, u: ng.asin(u)),
    "acos": _Function(1, math.acos, np.arccos, lambda ng, u: ng.acos(u)),
    "atan2": _Function(2, math.atan2, np.arctan2, lambda ng, a, b: ng.atan2(a, b)),
    # IfPos has a symbolic derivative (the branch's), so ∇min/∇max are exact off the kink.
    "min": _Function(2, min, np.minimum, lambda ng, a, b: ng.IfPos(a - b, b, a)),
    "max": _Function(2, max, np.maximum, lambda ng, a, b: ng.IfPos(a - b, a, b)),
}

#: Named constants a formula may use.
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}

_BINARY = {
    ast.Add: ("+", lambda a, b: a + b),
    ast.Sub: ("-", lambda a, b: a - b),
    ast.Mult: ("*", lambda a, b: a * b),
    ast.Div: ("/", lambda a, b: a / b),
    ast.Pow: ("**", None),  # per backend: math.pow / np.power / CF **
}

_ARITHMETIC = {symbol: fn for symbol, fn in _BINARY.values() if fn is not None}

_FORBIDDEN_OPERATORS = {
    ast.BitXor: "^", ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.LShift: "<<",
    ast.RShift: ">>", ast.BitAnd: "&", ast.BitOr: "|", ast.Invert: "~", ast.Not: "not",
}

_FORBIDDEN_NODES = {
    ast.Attribute: "attribute access", ast.Subscript: "subscript", ast.Lambda: "lambda",
    ast.ListComp: "comprehension", ast.SetComp: "comprehension", ast.DictComp: "comprehension",
    ast.GeneratorExp: "comprehension", ast.Compare: "comparison", ast.BoolOp: "boolean operator",
    ast.IfExp: "conditional expression", ast.NamedExpr: "assignment", ast.JoinedStr: "f-string",
    ast.List: "list", ast.Tuple: "tuple", ast.Dict: "dict", ast.Set: "set",
    ast.Starred: "starred argument", ast.Slice: "slice",
}


# The checked tree: small tuples, so that the three back ends below are plain
# recursive functions and nothing of the user's AST survives compilation.
#   ("const", value) | ("var", name) | ("neg", a) | ("bin", op, a, b) | ("call", fname, args)


class _Checker:
    """Walk a parsed formula, reject what is not whitelisted, fold constant subtrees."""

    def __init__(self, text: str, name: str, variables: Mapping[str, object]):
        self.text = text
        self.name = name
        self.variables = variables
        self.names_used: set[str] = set()

    def fail(self, what: str, hint: str = "") -> ParameterError:
        message = f"{self.name}: {what}"
        if _quoted(self.text) not in what:  # the offending piece is not the whole formula
            message += f" in {_quoted(self.text)}"
        return ParameterError(message + (f" ({hint})" if hint else ""))

    def segment(self, node: ast.AST) -> str:
        return _quoted(ast.get_source_segment(self.text, node) or type(node).__name__)

    def allowed(self) -> str:
        return "allowed: " + ", ".join([*self.variables, *CONSTANTS, *FUNCTIONS])

    def check(self, node: ast.AST):
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name_(node)
        if isinstance(node, ast.UnaryOp):
            return self.unary(node)
        if isinstance(node, ast.BinOp):
            return self.binary(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        kind = _FORBIDDEN_NODES.get(type(node), "construct")
        raise self.fail(f"{kind} {self.segment(node)} is not allowed")

    def constant(self, node: ast.Constant):
        value = node.value
        if isinstance(value, (str, bytes)):
            raise self.fail(f"string {self.segment(node)} is not allowed")
        # bool is an int subclass; True/False in a growth rate is a typo, not a number.
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"constant {self.segment(node)} is not allowed")
        return self.finite(self.fold(lambda: float(value)), node)  # 1e999, 10**400

    def name_(self, node: ast.Name):
        ident = node.id
        if ident in self.variables:
            self.names_used.add(ident)
            return ("var", ident)
        if ident in CONSTANTS:
            return ("const", CONSTANTS[ident])
        if ident in FUNCTIONS:
            raise self.fail(f"function {ident!r} used without a call", f"write {ident}(...)")
        raise self.fail(f"unknown name {ident!r}", self.allowed())

    def unary(self, node: ast.UnaryOp):
        if isinstance(node.op, ast.UAdd):
            return self.check(node.operand)
        if isinstance(node.op, ast.USub):
            operand = self.check(node.operand)
            if operand[0] == "const":
                return ("const", -operand[1])
            return ("neg", operand)
        symbol = _FORBIDDEN_OPERATORS.get(type(node.op), type(node.op).__name__)
        raise self.fail(f"operator {symbol!r} is not allowed")

    def binary(self, node: ast.BinOp):
        op = type(node.op)
        if op not in _BINARY:
            symbol = _FORBIDDEN_OPERATORS.get(op, op.__name__)
            hint = "use '**' for powers" if op is ast.BitXor else "allowed: + - * / **"
            raise self.fail(f"operator {symbol!r} is not allowed", hint)
        symbol = _BINARY[op][0]
        left, right = self.check(node.left), self.check(node.right)
        if symbol == "/" and right == ("const", 0.0):
            raise self.fail(f"division by zero in {self.segment(node)}")
        if left[0] == "const" and right[0] == "const":
            # math.pow, not **: (-8)**(1/3) must fail (not turn complex), and float
            # exponents keep 9**9**9 an OverflowError instead of a huge-int computation.
            operation = math.pow if symbol == "**" else _ARITHMETIC[symbol]
            return self.finite(self.fold(lambda: operation(left[1], right[1])), node)
        return ("bin", symbol, left, right)

    def call(self, node: ast.Call):
        if not isinstance(node.func, ast.Name):
            raise self.fail(f"call of {self.segment(node.func)} is not allowed",
                            "only " + ", ".join(FUNCTIONS) + " can be called")
        fname = node.func.id
        if fname not in FUNCTIONS:
            if fname in self.variables or fname in CONSTANTS:
                raise self.fail(f"{fname!r} is not a function")
            raise self.fail(f"unknown name {fname!r}", self.allowed())
        if node.keywords:
            raise self.fail(f"keyword arguments are not allowed: {self.segment(node)}")
        function = FUNCTIONS[fname]
        if len(node.args) != function.nargs:
            plural = "s" if function.nargs > 1 else ""
            raise self.fail(f"{fname} takes {function.nargs} argument{plural}, "
                            f"got {len(node.args)}: {self.segment(node)}")
        args = tuple(self.check(arg) for arg in node.args)
        if all(arg[0] == "const" for arg in args):
            return self.finite(self.fold(lambda: function.math(*(a[1] for a in args))), node)
        return ("call", fname, args)

    def fold(self, compute: Callable[[], float]):
        try:
            return ("const", float(compute()))
        except (ArithmeticError, ValueError):  # ZeroDivision, Overflow, math domain error
            return None

    def finite(self, folded, node: ast.AST):
        if folded is None or not math.isfinite(folded[1]):
            raise self.fail(f"{self.segment(node)} is not a finite number")
        return folded


def _to_cf(tree, ng, leaves: Mapping[str, object]):
    """Build the CoefficientFunction of a checked tree."""
    kind = tree[0]
    if kind == "const":
        return ng.CoefficientFunction(tree[1])
    if kind == "var":
        return leaves[tree[1]]
    if kind == "neg":
        return -_to_cf(tree[1], ng, leaves)
    if kind == "bin":
        symbol, a, b = tree[1:]
        left = _to_cf(a, ng, leaves)
        # A plain float exponent keeps x**2 a power NGSolve differentiates as b x^(b-1),
        # which stays finite for negative x (the a**b log(a) term would not).
        right = b[1] if b[0] == "const" else _to_cf(b, ng, leaves)
        if symbol == "**":
            if isinstance(right, float) and right.is_integer() and abs(right) <= 64:
                # NGSolve's vectorised pow with a float exponent is NaN for a negative
                # base ((y-1)**2.0 integrates to NaN); integer powers are exact products.
                n = int(right)
                return left**n if n >= 0 else 1 / left ** (-n)
            return left ** right
        return _ARITHMETIC[symbol](left, right)
    fname, args = tree[1:]
    return FUNCTIONS[fname].ngsolve(ng, *(_to_cf(a, ng, leaves) for a in args))


def _to_numpy(tree, values: Mapping[str, np.ndarray]):
    """Evaluate a checked tree on float arrays."""
    kind = tree[0]
    if kind == "const":
        return np.float64(tree[1])
    if kind == "var":
        return values[tree[1]]
    if kind == "neg":
        return -_to_numpy(tree[1], values)
    if kind == "bin":
        symbol, a, b = tree[1:]
        left, right = _to_numpy(a, values), _to_numpy(b, values)
        if symbol == "**":
            return np.power(left, right)
        return _ARITHMETIC[symbol](left, right)
    fname, args = tree[1:]
    return FUNCTIONS[fname].numpy(*(_to_numpy(a, values) for a in args))


@dataclass(frozen=True, eq=False)
class Expression:
    """A checked user formula, compiled for NGSolve and for numpy.

    Build it with :func:`compile_expression`, not directly.

    Attributes
    ----------
    text : str
        The formula as given, each run of whitespace (newlines too) made one space.
    names_used : frozenset of str
        The variables the formula uses (constants and functions excluded).
    cf : ngsolve.CoefficientFunction
        The compiled formula; time enters through the caller's ``ngsolve.Parameter``,
        so ``t.Set(...)`` changes its value without recompiling.
    is_constant : bool
        True if the formula uses no variable.
    value : float or None
        The formula's value if :attr:`is_constant`, else None.
    name : str
        What the formula is (e.g. ``"physics.S"``), used in error messages.
    """

    text: str
    names_used: frozenset
    cf: object = field(repr=False)
    is_constant: bool
    value: float | None
    name: str = "expression"
    _tree: tuple = field(repr=False, default=("const", 0.0))
    _variables: Mapping = field(repr=False, default_factory=dict)  # name -> CF leaf in cf
    _defaults: Mapping = field(repr=False, default_factory=dict)  # name -> as the caller gave it

    def __str__(self) -> str:
        return self.text

    def grad(self, *, wrt=("x", "y")):
        """Exact partial derivatives of :attr:`cf`, by NGSolve's symbolic ``Diff``.

        Parameters
        ----------
        wrt : str or sequence of str
            Variable names to differentiate with respect to, default ``("x", "y")``.
            A name not among the compiled variables may be ``"x"``, ``"y"`` or ``"z"``
            (then ``ngsolve.x``, ... is used), so a constant or a function of ``s``
            alone still has a gradient in space.

        Returns
        -------
        ngsolve.CoefficientFunction
            Vector CF of dimension ``len(wrt)``: (∂/∂wrt[0], ∂/∂wrt[1], ...). Derivatives
            through variables that are themselves CFs of x, y (such as an arc-length
            ``s``) follow the chain rule.

        Raises
        ------
        ParameterError
            If a name in `wrt` is neither a variable nor a coordinate.
        """
        import ngsolve as ng

        if isinstance(wrt, str):
            wrt = (wrt,)
        coordinates = {"x": ng.x, "y": ng.y, "z": ng.z}
        parts = []
        for var in wrt:
            if var in self._variables:
                leaf = self._variables[var]
            elif var in coordinates:
                leaf = coordinates[var]
            else:
                raise ParameterError(
                    f"{self.name}: cannot differentiate {_quoted(self.text)} "
                    f"with respect to {var!r} (variables: {', '.join(self._variables) or 'none'})")
            parts.append(self.cf.Diff(leaf))
        return ng.CoefficientFunction(tuple(parts))

    def evaluate(self, **values):
        """Evaluate the formula with numpy, vectorised over arrays.

        Parameters
        ----------
        **values : float or array_like
            A value for each variable in :attr:`names_used`; arrays broadcast against
            each other. A variable compiled from an ``ngsolve.Parameter`` (such as ``t``)
            or from a number may be left out: its current value is used.

        Returns
        -------
        float or numpy.ndarray
            A float if every value is a scalar, else an array of the broadcast shape of
            all given values (also for a constant formula, so results line up with points).

        Raises
        ------
        ParameterError
            If a used variable has no value, or a keyword is not a variable.
        """
        unknown = sorted(set(values) - set(self._variables))
        if unknown:
            raise ParameterError(
                f"{self.name}: no variable {unknown[0]!r} in {_quoted(self.text)} "
                f"(variables: {', '.join(self._variables) or 'none'})")
        arrays = {}
        for var in self.names_used:
            if var in values:
                arrays[var] = values[var]
                continue
            default = self._defaults[var]
            if isinstance(default, Real):
                arrays[var] = default
            elif callable(getattr(default, "Get", None)):  # ngsolve.Parameter
                arrays[var] = default.Get()
            else:
                raise ParameterError(
                    f"{self.name}: no value given for {var!r} in {_quoted(self.text)}")
        try:
            arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
            shape = np.broadcast_shapes(*(np.shape(v) for v in values.values()), ())
        except (TypeError, ValueError) as error:
            message = f"{self.name}: bad values for {_quoted(self.text)}: {error}"
            raise ParameterError(message) from None
        result = np.broadcast_to(_to_numpy(self._tree, arrays), shape)
        return float(result) if result.ndim == 0 else np.array(result)


def _check_variables(variables: Mapping[str, object], name: str, ng) -> dict[str, object]:
    """CF leaf for each variable; numbers become constant CFs."""
    leaves = {}
    for var, value in variables.items():
        if not isinstance(var, str) or not var.isidentifier() or keyword.iskeyword(var):
            raise ParameterError(f"{name}: variable name {var!r} is not an identifier")
        if var in FUNCTIONS or var in CONSTANTS:
            raise ParameterError(f"{name}: variable name {var!r} clashes with a built-in")
        if isinstance(value, Real) and not isinstance(value, bool):
            leaves[var] = ng.CoefficientFunction(float(value))
        elif isinstance(value, ng.CoefficientFunction):  # includes ngsolve.Parameter
            leaves[var] = value
        else:
            raise ParameterError(
                f"{name}: variable {var!r} must be a number or an NGSolve CoefficientFunction, "
                f"got {type(value).__name__}")
    return leaves


class Formula(NamedTuple):
    """A checked formula without NGSolve: what :func:`check_formula` returns."""

    text: str
    names_used: frozenset
    value: float | None  # the formula's value if it uses no variable
    tree: tuple = ("const", 0.0)

    @property
    def is_constant(self) -> bool:
        return self.value is not None

    def evaluate(self, **values):
        """The formula on numpy arrays (a value for each name it uses; they broadcast)."""
        missing = self.names_used - set(values)
        if missing:
            raise ParameterError(f"{self.text!r}: no value for {', '.join(sorted(missing))}")
        with np.errstate(all="ignore"):
            return np.asarray(_to_numpy(self.tree, {k: np.asarray(v, dtype=float) for k, v in values.items()}))


def _parse(text, variables, name: str):
    """The one-line text, the checked tree and the names used; ParameterError naming `name`."""
    if isinstance(text, Real) and not isinstance(text, bool):
        text = repr(float(text))
    if not isinstance(text, str):
        raise ParameterError(f"{name}: expected a formula (a string), got {type(text).__name__}")
    # One line: a TOML multi-line string is still one formula, and messages stay one line.
    text = " ".join(text.split())
    if not text:
        raise ParameterError(f"{name}: empty expression")
    if len(text) > MAX_LENGTH:
        raise ParameterError(f"{name}: expression longer than {MAX_LENGTH} characters")
    try:
        parsed = ast.parse(text, mode="eval")
    except SyntaxError as error:
        where = f" at column {error.offset}" if error.offset else ""
        message = f"{name}: syntax error{where} in {_quoted(text)}: {error.msg}"
        raise ParameterError(message) from None
    except (ValueError, RecursionError, MemoryError):  # null bytes; a parser stack overflow
        raise ParameterError(f"{name}: cannot parse {_quoted(text)}") from None
    checker = _Checker(text, name, variables)
    try:
        tree = checker.check(parsed.body)
    except RecursionError:
        raise ParameterError(f"{name}: expression nested too deeply in {_quoted(text)}") from None
    return text, tree, frozenset(checker.names_used)


def check_formula(text, variables, *, name: str = "expression") -> Formula:
    """Check a formula against the whitelist without compiling it (no NGSolve).

    Parameters
    ----------
    text : str or float
        The formula (see :func:`compile_expression`).
    variables : iterable of str
        The names it may use, e.g. ``("x", "y", "t")``.
    name : str
        What the formula is; every error message starts with it.

    Returns
    -------
    Formula
        ``names_used`` and, for a formula without variables, its ``value``.

    Raises
    ------
    ParameterError
        As :func:`compile_expression`.
    """
    text, tree, used = _parse(text, dict.fromkeys(variables), name)
    return Formula(text, used, tree[1] if tree[0] == "const" else None, tree)


def compile_expression(text: str, variables: Mapping[str, object], *,
                       name: str = "expression") -> Expression:
    """Check a user formula against the whitelist and compile it.

    Parameters
    ----------
    text : str
        The formula, Python syntax: numbers, the names in `variables`, ``pi``, ``e``,
        unary ``+ -``, binary ``+ - * / **``, parentheses and the functions in
        :data:`FUNCTIONS` (``atan2``, ``min``, ``max`` take two arguments). A real
        number is accepted too and compiled as a constant.
    variables : mapping of str to CoefficientFunction, ngsolve.Parameter or float
        The names a formula may use, e.g. ``{"x": ngsolve.x, "y": ngsolve.y, "t": t}``
        with ``t = ngsolve.Parameter(0.0)``; for γ also ``"s"`` (normalised arc length).
    name : str
        What the formula is, e.g. ``"physics.S"``; every error message starts with it.

    Returns
    -------
    Expression

    Raises
    ------
    ParameterError
        On a syntax error, a name or construct outside the whitelist (the message
        names the offending piece and, for unknown names, lists the allowed ones), a
        division by a constant zero, or a constant part that is not a finite number.

    Examples
    --------
    >>> import ngsolve
    >>> t = ngsolve.Parameter(0.0)
    >>> S = compile_expression("2*(1+x)*exp(-t)", {"x": ngsolve.x, "y": ngsolve.y, "t": t},
    ...                        name="physics.S")
    >>> S.evaluate(x=0.5)
    3.0
    >>> sorted(S.names_used)
    ['t', 'x']
    """
    import ngsolve as ng

    leaves = _check_variables(variables, name, ng)
    text, tree, used = _parse(text, variables, name)
    try:
        cf = _to_cf(tree, ng, leaves)
    except RecursionError:
        raise ParameterError(f"{name}: expression nested too deeply in {_quoted(text)}") from None
    constant = tree[0] == "const"
    return Expression(text=text, names_used=used, cf=cf,
                      is_constant=constant, value=tree[1] if constant else None, name=name,
                      _tree=tree, _variables=leaves, _defaults=dict(variables))
