"""Tests of ngslimb.model.expressions: the whitelist compiler of user formulas.

Each formula is checked three ways at a few points of the unit square: the compiled
CoefficientFunction, :meth:`Expression.evaluate`, and numpy written by hand.
"""

import math

import numpy as np
import pytest

ngsolve = pytest.importorskip("ngsolve")

from ngslimb.errors import ParameterError
from ngslimb.model.expressions import CONSTANTS, FUNCTIONS, Expression, compile_expression

POINTS = [(0.3, 0.6), (0.7, 0.2), (0.55, 0.85), (0.1, 0.4)]
X = np.array([p[0] for p in POINTS])
Y = np.array([p[1] for p in POINTS])


@pytest.fixture(scope="module")
def mesh():
    return ngsolve.Mesh(ngsolve.unit_square.GenerateMesh(maxh=0.3))


@pytest.fixture
def variables():
    return {"x": ngsolve.x, "y": ngsolve.y, "t": ngsolve.Parameter(0.0)}


def at_points(cf, mesh):
    """Values of a scalar CF at POINTS, shape (len(POINTS),)."""
    return np.array([cf(mesh(x0, y0)) for x0, y0 in POINTS])


def vector_at_points(cf, mesh):
    """Values of a vector CF at POINTS, shape (len(POINTS), cf.dim)."""
    return np.array([cf(mesh(x0, y0)) for x0, y0 in POINTS])


# (formula, the same written in numpy); every whitelisted function appears at least once.
CASES = [
    ("1 + 2*x - y/3", lambda x, y: 1 + 2 * x - y / 3),
    ("-x**2 + +y", lambda x, y: -(x**2) + y),
    ("2**-x * (x - y)**2", lambda x, y: 2.0**-x * (x - y) ** 2),
    ("x**y", lambda x, y: x**y),
    ("(x - 1)**3", lambda x, y: (x - 1) ** 3),
    ("sin(x)*cos(y) + tan(x/2)", lambda x, y: np.sin(x) * np.cos(y) + np.tan(x / 2)),
    ("exp(-y**2) + log(1 + x) + sqrt(1 + x**2)",
     lambda x, y: np.exp(-(y**2)) + np.log(1 + x) + np.sqrt(1 + x**2)),
    ("abs(x - 0.5) + tanh(3*x - 1)", lambda x, y: np.abs(x - 0.5) + np.tanh(3 * x - 1)),
    ("sinh(x) - cosh(y) + atan(x*y)", lambda x, y: np.sinh(x) - np.cosh(y) + np.arctan(x * y)),
    ("asin(x/2) + acos(y - 0.5)", lambda x, y: np.arcsin(x / 2) + np.arccos(y - 0.5)),
    ("atan2(y, 1 + x) + min(x, y) * max(x, 2*y)",
     lambda x, y: np.arctan2(y, 1 + x) + np.minimum(x, y) * np.maximum(x, 2 * y)),
    ("2*pi*x + e", lambda x, y: 2 * np.pi * x + np.e),
    ("tanh(1000*x)", lambda x, y: np.tanh(1000 * x)),
]


@pytest.mark.parametrize("text, reference", CASES, ids=[c[0] for c in CASES])
def test_cf_evaluate_and_numpy_agree(text, reference, variables, mesh):
    expr = compile_expression(text, variables, name="physics.S")
    expected = reference(X, Y)
    np.testing.assert_allclose(at_points(expr.cf, mesh), expected, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(expr.evaluate(x=X, y=Y), expected, rtol=1e-13, atol=1e-14)
    assert expr.evaluate(x=0.3, y=0.6) == pytest.approx(reference(0.3, 0.6), rel=1e-13)
    assert not expr.is_constant and expr.value is None


def test_every_function_is_covered():
    used = {name for text, _ in CASES for name in FUNCTIONS if f"{name}(" in text}
    assert used == set(FUNCTIONS)


def test_names_used(variables):
    expr = compile_expression("sin(pi*x) * exp(-t)", variables)
    assert expr.names_used == {"x", "t"}
    assert isinstance(expr, Expression) and str(expr) == "sin(pi*x) * exp(-t)"


def test_constant_formula(variables, mesh):
    expr = compile_expression(" 2*pi/4 + sqrt(e**2) ", variables, name="physics.gamma")
    expected = math.pi / 2 + math.e
    assert expr.is_constant and expr.names_used == set()
    assert expr.value == pytest.approx(expected, rel=1e-15)
    np.testing.assert_allclose(at_points(expr.cf, mesh), expected, rtol=1e-15)
    np.testing.assert_allclose(vector_at_points(expr.grad(), mesh), 0.0)
    # A constant broadcasts to the points it is evaluated at.
    np.testing.assert_allclose(expr.evaluate(x=X, y=Y), np.full(X.shape, expected))
    assert expr.evaluate() == pytest.approx(expected)


def test_number_is_accepted_as_text(variables):
    expr = compile_expression(2, variables)
    assert expr.is_constant and expr.value == 2.0


# (formula, hand-computed (∂/∂x, ∂/∂y) in numpy)
GRADIENTS = [
    ("2*(1+x)*exp(-y**2)", lambda x, y: (2 * np.exp(-(y**2)), -4 * y * (1 + x) * np.exp(-(y**2)))),
    ("sin(x)*cos(y)", lambda x, y: (np.cos(x) * np.cos(y), -np.sin(x) * np.sin(y))),
    ("sqrt(1+x**2)", lambda x, y: (x / np.sqrt(1 + x**2), 0 * y)),
    ("atan2(y, 1+x)", lambda x, y: (-y / ((1 + x) ** 2 + y**2), (1 + x) / ((1 + x) ** 2 + y**2))),
    ("(x - 1)**2 * y", lambda x, y: (2 * (x - 1) * y, (x - 1) ** 2)),
    ("x**y", lambda x, y: (y * x ** (y - 1), x**y * np.log(x))),
    ("tan(x) + log(y)", lambda x, y: (1 / np.cos(x) ** 2, 1 / y)),
    ("sinh(x*y) + cosh(x)", lambda x, y: (y * np.cosh(x * y) + np.sinh(x), x * np.cosh(x * y))),
    ("tanh(3*x - 1)", lambda x, y: (3 * (1 - np.tanh(3 * x - 1) ** 2), 0 * y)),
    ("tanh(1000*x)", lambda x, y: (1000 * (1 - np.tanh(1000 * x) ** 2), 0 * y)),
    ("atan(x) + asin(y/2) + acos(x/2)",
     lambda x, y: (1 / (1 + x**2) - 0.5 / np.sqrt(1 - x**2 / 4), 0.5 / np.sqrt(1 - y**2 / 4))),
    # Away from the kinks (|x - 0.5| > 0.05, x != y, x != 2y at POINTS) the one-sided
    # derivative is the derivative.
    ("abs(x - 0.5)", lambda x, y: (np.sign(x - 0.5), 0 * y)),
    ("min(x, y)", lambda x, y: ((x < y) * 1.0, (y < x) * 1.0)),
    ("max(x**2, 2*y)", lambda x, y: ((x**2 > 2 * y) * 2 * x, (2 * y > x**2) * 2.0)),
]


@pytest.mark.parametrize("text, reference", GRADIENTS, ids=[g[0] for g in GRADIENTS])
def test_grad_is_exact(text, reference, variables, mesh):
    grad = compile_expression(text, variables).grad()
    assert grad.dim == 2
    expected = np.column_stack(np.broadcast_arrays(*reference(X, Y)))
    np.testing.assert_allclose(vector_at_points(grad, mesh), expected, rtol=1e-12, atol=1e-13)


def test_grad_with_respect_to_time_and_one_name(variables, mesh):
    t = variables["t"]
    t.Set(0.25)
    expr = compile_expression("x*exp(-2*t)", variables)
    dt = expr.grad(wrt="t")
    assert dt.dim == 1
    np.testing.assert_allclose(at_points(dt, mesh), -2 * X * math.exp(-0.5), rtol=1e-13)


def test_grad_through_a_variable_cf(mesh):
    # γ gets an arc-length CF s(x, y); ∇ follows the chain rule through it.
    s = ngsolve.sqrt(ngsolve.x**2 + ngsolve.y**2)
    expr = compile_expression("1 + s**2", {"s": s}, name="physics.gamma")
    assert expr.names_used == {"s"}
    np.testing.assert_allclose(vector_at_points(expr.grad(), mesh), np.column_stack([2 * X, 2 * Y]),
                               rtol=1e-13)


def test_grad_unknown_name(variables):
    with pytest.raises(ParameterError, match=r"^physics\.S: cannot differentiate .* 'q'"):
        compile_expression("x", variables, name="physics.S").grad(wrt=("x", "q"))


def test_time_parameter_changes_value(variables, mesh):
    t = variables["t"]
    expr = compile_expression("x*exp(-t) + t", variables, name="physics.S")
    np.testing.assert_allclose(at_points(expr.cf, mesh), X, rtol=1e-14)
    t.Set(0.3)
    expected = X * math.exp(-0.3) + 0.3
    np.testing.assert_allclose(at_points(expr.cf, mesh), expected, rtol=1e-14)
    # evaluate takes t's current value unless one is given.
    np.testing.assert_allclose(expr.evaluate(x=X), expected, rtol=1e-14)
    np.testing.assert_allclose(expr.evaluate(x=X, t=1.0), X * math.exp(-1) + 1, rtol=1e-14)


def test_number_variable(mesh):
    expr = compile_expression("a*x", {"x": ngsolve.x, "a": 3})
    np.testing.assert_allclose(at_points(expr.cf, mesh), 3 * X)
    assert expr.evaluate(x=2.0) == 6.0


def test_evaluate_broadcasts(variables):
    expr = compile_expression("x + 10*y", variables)
    out = expr.evaluate(x=np.arange(3)[:, None], y=np.arange(2)[None, :])
    assert out.shape == (3, 2) and out[2, 1] == 12.0
    assert isinstance(expr.evaluate(x=1, y=2), float)


@pytest.mark.parametrize("values, match", [
    ({"x": 1.0}, r"no value given for 'y'"),
    ({"x": 1.0, "y": 1.0, "w": 2.0}, r"no variable 'w'"),
])
def test_evaluate_errors(values, match, variables):
    expr = compile_expression("x + y", variables, name="physics.S")
    with pytest.raises(ParameterError, match=r"^physics\.S: " + match):
        expr.evaluate(**values)


# (formula, a piece the message must contain)
ERRORS = [
    ("2*z", "unknown name 'z'"),
    ("__import__('os')", "unknown name '__import__'"),
    ("().__class__", "attribute access"),
    ("x.real", "attribute access 'x.real'"),
    ("x[0]", "subscript 'x[0]'"),
    ("x^2", "'^' is not allowed"),
    ("x % 2", "'%' is not allowed"),
    ("sin(x=1)", "keyword arguments"),
    ("'abc'", "string"),
    ("b'abc'", "string"),
    ("2*(x", "syntax error"),
    ("x +", "syntax error"),
    ("", "empty expression"),
    ("1/0", "division by zero"),
    ("x/(1 - 1)", "division by zero in 'x/(1 - 1)'"),
    ("log(0) * x", "'log(0)' is not a finite number"),
    ("exp(1000)", "not a finite number"),
    ("9**9**9", "not a finite number"),
    ("(-8)**(1/3)", "not a finite number"),
    ("1e999", "not a finite number"),
    ("lambda: x", "lambda"),
    ("[x for x in y]", "comprehension"),
    ("x < 1", "comparison"),
    ("x and y", "boolean operator"),
    ("not x", "'not' is not allowed"),
    ("x if y else 1", "conditional expression"),
    ("(x, y)", "tuple"),
    ("True", "constant 'True'"),
    ("1j", "constant '1j'"),
    ("sin", "function 'sin' used without a call"),
    ("x(2)", "'x' is not a function"),
    ("atan2(x)", "atan2 takes 2 arguments, got 1"),
    ("sin(x, y)", "sin takes 1 argument, got 2"),
    ("sin(*x)", "starred argument"),
    ("sin(x)(y)", "call of 'sin(x)'"),
    ("(x := 1)", "assignment"),
    ("f'{x}'", "f-string"),
    ("+".join(["x"] * 1500), "longer than"),
]


@pytest.mark.parametrize("text, piece", ERRORS, ids=[e[0][:30] for e in ERRORS])
def test_errors_name_the_parameter(text, piece, variables):
    with pytest.raises(ParameterError) as info:
        compile_expression(text, variables, name="physics.S")
    message = str(info.value)
    assert message.startswith("physics.S: "), message
    assert piece in message, message
    assert "\n" not in message


def test_unknown_name_lists_allowed(variables):
    with pytest.raises(ParameterError) as info:
        compile_expression("2*z", variables, name="physics.S")
    allowed = ", ".join([*variables, *CONSTANTS, *FUNCTIONS])
    assert str(info.value) == f"physics.S: unknown name 'z' in '2*z' (allowed: {allowed})"


@pytest.mark.parametrize("bad, match", [
    ({"pi": ngsolve.x}, "clashes with a built-in"),
    ({"sin": ngsolve.x}, "clashes with a built-in"),
    ({"for": ngsolve.x}, "not an identifier"),
    ({"x": "ngsolve.x"}, "must be a number or an NGSolve CoefficientFunction"),
])
def test_bad_variables(bad, match):
    with pytest.raises(ParameterError, match=r"^physics\.S: .*" + match):
        compile_expression("1", bad, name="physics.S")


def test_deep_nesting_is_an_error_not_a_crash(variables):
    text = "-" * 1900 + "x"  # short enough for MAX_LENGTH, deeper than the recursion limit
    try:
        expr = compile_expression(text, variables, name="physics.S")
    except ParameterError as error:
        assert str(error).startswith("physics.S: ")
    else:
        assert expr.evaluate(x=2.0, y=0.0) == 2.0


def test_whitespace_and_newlines_are_one_formula(variables):
    expr = compile_expression("2 *\n  (1 + x)\n", variables)
    assert expr.text == "2 * (1 + x)" and expr.evaluate(x=1.0) == 4.0


def test_module_imports_no_ngsolve_at_top_level():
    # The CLI and the numpy-only modules import ngslimb.model.expressions; NGSolve loads on first use.
    import ast as ast_module

    import ngslimb.model.expressions as module

    with open(module.__file__, encoding="utf-8") as file:
        tree = ast_module.parse(file.read())
    imported = {alias.name.split(".")[0] for node in tree.body
                if isinstance(node, (ast_module.Import, ast_module.ImportFrom))
                for alias in node.names}
    imported |= {node.module.split(".")[0] for node in tree.body
                 if isinstance(node, ast_module.ImportFrom) and node.module}
    assert "ngsolve" not in imported and "netgen" not in imported


def test_integer_powers_of_negative_bases_integrate_finitely():
    # NGSolve's vectorised pow with a float exponent gives NaN for a negative base;
    # quadrature (ngsolve.Integrate) uses that path, point evaluation does not.
    import ngsolve as ng

    mesh = ng.Mesh(ng.unit_square.GenerateMesh(maxh=0.3))
    leaves = {"x": ng.x, "y": ng.y}
    cases = [("(y-1)**2", 1 / 3), ("(y-1)**2.0", 1 / 3), ("(x-2)**-2", 0.5), ("exp(-(y-1)**2)", 0.7468241328124271)]
    for text, exact in cases:
        e = compile_expression(text, leaves, name="physics.S")
        assert ng.Integrate(e.cf, mesh) == pytest.approx(exact, rel=1e-3), text
        g = ng.Integrate(e.grad(), mesh)
        assert np.all(np.isfinite(g)), text
