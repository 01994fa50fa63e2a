"""A small, whitelisted expression language for state-dependent forces (no ``eval`` of user text).

Rig files carry discovered (or user-written) force terms as text, e.g.
``"cos(theta) * theta_dot"``.  The text is parsed with :func:`ast.parse`
and every node is checked against a whitelist; anything else (attributes,
subscripts, comprehensions, keywords, strings, unknown names, calls of
anything but the functions below) raises :class:`ExpressionError`.  The
checked tree is then *re-rendered* by this module into canonical,
fully parenthesised source that names only the variables, the numbers and
the ``math`` / ``numpy`` functions listed here, so what is compiled is
never the user's text.

Grammar: numbers, the variables

==============  =====================================  =======
``x``           cart position                          m
``theta``       pendulum angle (0 hanging)             rad
``x_dot``       cart speed                             m/s
``theta_dot``   pendulum rate                          rad/s
``u``           saturated input (V for a dc_motor)     V
==============  =====================================  =======

the constant ``pi``, ``+ - * / **`` (the exponent must be a number),
unary minus, and the functions ``sin cos tan tanh exp sqrt abs sign``
(one argument each; ``sign(0) = 0``).
"""
import ast
import math

import numpy as np

from ipb_msgs.errors import IpbError

#: Variable name -> argument name of a term's ``force(x, th, xd, thd, u, p, i)``.
VARIABLES = {"x": "x", "theta": "th", "x_dot": "xd", "theta_dot": "thd", "u": "u"}
CONSTANTS = {"pi": repr(math.pi)}
FUNCTIONS = ("sin", "cos", "tan", "tanh", "exp", "sqrt", "abs", "sign")
#: Longest expression text accepted [characters].
MAX_LENGTH = 300

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


class ExpressionError(IpbError, ValueError):
    """An expression uses something outside the whitelisted language."""


def _check(node):
    """Validate ``node`` recursively; returns the node."""
    if isinstance(node, ast.Expression):
        _check(node.body)
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in _BINOPS:
            raise ExpressionError(f"operator {type(node.op).__name__} is not allowed")
        if isinstance(node.op, ast.Pow) and not _is_number(node.right):
            raise ExpressionError("the exponent of ** must be a number")
        _check(node.left)
        _check(node.right)
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, (ast.USub, ast.UAdd)):
            raise ExpressionError(f"unary {type(node.op).__name__} is not allowed")
        _check(node.operand)
    elif isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)) \
                or not math.isfinite(node.value):
            raise ExpressionError(f"constant {node.value!r} is not a finite number")
    elif isinstance(node, ast.Name):
        if node.id not in VARIABLES and node.id not in CONSTANTS:
            raise ExpressionError(f"unknown name {node.id!r} (allowed: {', '.join([*VARIABLES, *CONSTANTS])})")
    elif isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            raise ExpressionError(f"only the functions {', '.join(FUNCTIONS)} may be called")
        if node.keywords or len(node.args) != 1:
            raise ExpressionError(f"{node.func.id}() takes exactly one positional argument")
        _check(node.args[0])
    else:
        raise ExpressionError(f"{type(node).__name__} is not allowed in an expression")
    return node


def _is_number(node):
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        return _is_number(node.operand)
    return isinstance(node, ast.Constant) and not isinstance(node.value, bool) \
        and isinstance(node.value, (int, float))


def parse(text):
    """Checked syntax tree of ``text``; raises :class:`ExpressionError`."""
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError("an expression must be a non-empty string")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"cannot parse {text!r}: {exc.msg}") from None
    return _check(tree)


def _render(node, names, fn):
    """Source of a checked node; ``names`` maps variables, ``fn(name, arg_src)`` renders calls."""
    if isinstance(node, ast.Expression):
        return _render(node.body, names, fn)
    if isinstance(node, ast.BinOp):
        return f"({_render(node.left, names, fn)} {_BINOPS[type(node.op)]} {_render(node.right, names, fn)})"
    if isinstance(node, ast.UnaryOp):
        return f"({'-' if isinstance(node.op, ast.USub) else '+'}{_render(node.operand, names, fn)})"
    if isinstance(node, ast.Constant):
        return repr(node.value) if isinstance(node.value, int) else repr(float(node.value))
    if isinstance(node, ast.Name):
        return names[node.id] if node.id in names else CONSTANTS[node.id]
    return fn(node.func.id, _render(node.args[0], names, fn))


_PREC = {ast.Add: 1, ast.Sub: 1, ast.Mult: 2, ast.Div: 2, ast.Pow: 4}


def _pretty(node):
    """``(source, precedence)`` of a checked node with the fewest parentheses Python needs."""
    if isinstance(node, ast.Expression):
        return _pretty(node.body)
    if isinstance(node, ast.BinOp):
        p = _PREC[type(node.op)]
        left, lp = _pretty(node.left)
        right, rp = _pretty(node.right)
        if lp < p or (p == 4 and lp <= 4):
            left = f"({left})"
        if rp < p or (rp == p and p in (1, 2)):
            right = f"({right})"
        op = _BINOPS[type(node.op)]
        return (f"{left}{op}{right}" if p >= 2 else f"{left} {op} {right}"), p
    if isinstance(node, ast.UnaryOp):
        inner, ip = _pretty(node.operand)
        return f"{'-' if isinstance(node.op, ast.USub) else '+'}{inner if ip >= 3 else f'({inner})'}", 3
    if isinstance(node, ast.Constant):
        return (repr(node.value) if isinstance(node.value, int) else repr(float(node.value))), 5
    if isinstance(node, ast.Name):
        return node.id, 5
    return f"{node.func.id}({_pretty(node.args[0])[0]})", 5


def canonical(text):
    """The expression re-rendered from its checked tree (spacing and parentheses normalised)."""
    return _pretty(parse(text))[0]


def _scalar_call(name, arg):
    if name == "abs":
        return f"abs({arg})"
    if name == "sign":
        return f"(1.0 if {arg} > 0.0 else (-1.0 if {arg} < 0.0 else 0.0))"
    return f"math.{name}({arg})"


def _array_call(name, arg):
    return f"np.{name}({arg})"


def scalar_source(text):
    """Python source of the expression over the force arguments ``x, th, xd, thd, u`` (``math`` only)."""
    return _render(parse(text), VARIABLES, _scalar_call)


def array_function(text):
    """``f(x, theta, x_dot, theta_dot, u) -> array``: the expression on numpy arrays."""
    src = _render(parse(text), {k: k for k in VARIABLES}, _array_call)
    code = f"def f(x, theta, x_dot, theta_dot, u):\n    return {src} + 0.0 * x\n"
    scope = {"np": np}
    exec(compile(code, "<ipb expression>", "exec"), scope)  # noqa: S102 - rendered from a checked tree
    return scope["f"]


def force_function(text, on):
    """A term ``force(x, th, xd, thd, u, p, i)`` returning ``p[i] * expr`` on the cart or the pivot.

    ``on`` is ``"cart"`` (force [N]) or ``"pivot"`` (torque [N m]).
    """
    if on not in ("cart", "pivot"):
        raise ExpressionError(f"on must be 'cart' or 'pivot', got {on!r}")
    src = scalar_source(text)
    ret = f"p[i] * ({src}), 0.0" if on == "cart" else f"0.0, p[i] * ({src})"
    code = f"def force(x, th, xd, thd, u, p, i):\n    return {ret}\n"
    scope = {"math": math}
    exec(compile(code, "<ipb expression>", "exec"), scope)  # noqa: S102 - rendered from a checked tree
    return scope["force"]
