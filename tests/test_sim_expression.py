"""The whitelisted expression language of the generic ``term`` effect."""
import math

import numpy as np
import pytest

from ipb_sim.expression import ExpressionError, array_function, canonical, force_function, parse


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "x.real", "x[0]", "open", "lambda: 1", "x if u else theta",
    "sin(x, u)", "sin(x=1)", "'a'", "x ** theta", "True", "1e400", "y", "[x]", "x @ u", "x // 2",
    "", "  ", "math.sin(x)", "(lambda: 0)()",
])
def test_rejects_anything_outside_the_language(text):
    with pytest.raises(ExpressionError):
        parse(text)


def test_rejects_long_text():
    with pytest.raises(ExpressionError):
        parse("x + " * 100 + "x")


@pytest.mark.parametrize("text,expected", [
    ("theta", 0.7), ("theta**3", 0.343), ("x - (u - theta)", 0.3 - (0.9 - 0.7)),
    ("cos(theta)*tanh(theta_dot/0.01)", math.cos(0.7) * math.tanh(2.0 / 0.01)),
    ("-2*x + 3", 2.4), ("sign(x_dot) * abs(x_dot)", -1.1), ("sqrt(u)*exp(x)", math.sqrt(0.9) * math.exp(0.3)),
    ("2**-1*pi", math.pi / 2), ("sign(0*x)", 0.0),
])
def test_values_agree_between_array_scalar_and_canonical(text, expected):
    args = (0.3, 0.7, -1.1, 2.0, 0.9)
    arr = array_function(text)(*(np.array([a]) for a in args))[0]
    arr_c = array_function(canonical(text))(*(np.array([a]) for a in args))[0]
    f, tau = force_function(text, "pivot")(*args, np.array([2.0]), 0)
    assert arr == pytest.approx(expected) and arr_c == pytest.approx(expected)
    assert f == 0.0 and tau == pytest.approx(2.0 * expected)
    assert canonical(canonical(text)) == canonical(text)


def test_cart_force_and_bad_side():
    f, tau = force_function("x", "cart")(0.5, 0, 0, 0, 0, np.array([-3.0]), 0)
    assert (f, tau) == (-1.5, 0.0)
    with pytest.raises(ExpressionError):
        force_function("x", "wheel")
