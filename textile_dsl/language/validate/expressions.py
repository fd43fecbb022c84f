"""Named values (``let``) and expressions with units, evaluated to plain numbers before the checks.

Every number of the language may be an expression: ``2*pitch/sin(45 deg)``, ``sqrt(area/2)``,
``(pi/4) rad``.  :func:`evaluate_tree` runs first in validation: it evaluates the ``let``
statements in source order and every :class:`~textile_dsl.language.ast.Quantity` that holds an
expression, and writes the result back as a plain number in model units (mm, mm2, deg) with the
model unit of its dimension (no unit for a plain number, which then takes the file's default unit
like any bare number).  Every later check and layer sees numbers only.

Dimensions are exponents of length and angle: ``mm*mm`` is an area, ``sqrt`` halves the
exponents, ``sin``/``cos``/``tan`` take an angle and give a plain number, ``+``/``-`` need equal
dimensions.  A bare number inside an expression is a plain number (``2*pitch``); ``pi`` is the
plain number pi.  A wrong dimension, a division by zero, ``sqrt`` of a negative value and an
unknown name are positioned errors with hints.

Examples
--------
>>> from textile_dsl.language.parser import parse_syntax
>>> from textile_dsl.language.validate.context import CheckContext
>>> tree = parse_syntax('''textile t { let pitch = 5 mm
...   cell 2*pitch/sin(45 deg) x 2*pitch/cos(45 deg); thickness pitch/10 }''')
>>> ctx = CheckContext(tree)
>>> sorted(evaluate_tree(ctx))
['pitch']
>>> cell = tree.statements[1]
>>> round(cell.x.value, 7), cell.x.unit.text, ctx.errors
(14.1421356, 'mm', [])
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

from textile_dsl.errors import SourceSpan
from textile_dsl.language import ast
from textile_dsl.language.units import UNIT_DIMENSION, UNIT_FACTORS
from textile_dsl.language.validate.context import MAX_ABS_NUMBER, CheckContext, fmt_number, suggest

__all__ = ["FUNCTIONS", "CONSTANTS", "Dim", "Value", "EvalError", "evaluate", "evaluate_tree", "describe_dim"]

#: (length exponent, angle exponent)
Dim = tuple[Fraction, Fraction]

_NONE: Dim = (Fraction(0), Fraction(0))
_LENGTH: Dim = (Fraction(1), Fraction(0))
_AREA: Dim = (Fraction(2), Fraction(0))
_ANGLE: Dim = (Fraction(0), Fraction(1))
_UNIT_DIM = {"length": _LENGTH, "area": _AREA, "angle": _ANGLE}
#: model unit of each dimension a quantity may have (None: a plain number)
_MODEL_UNIT: dict[Dim, str | None] = {_NONE: None, _LENGTH: "mm", _AREA: "mm2", _ANGLE: "deg"}

#: functions of expressions
FUNCTIONS = ("sqrt", "sin", "cos", "tan")
#: named constants of expressions
CONSTANTS = {"pi": math.pi}


@dataclasses.dataclass(frozen=True)
class Value:
    """A value in model units (mm, deg) with its dimension."""

    value: float
    dim: Dim


class EvalError(Exception):
    """An expression that cannot be evaluated, at ``span``."""

    def __init__(self, message: str, span: SourceSpan, hint: str | None = None, unknown: str | None = None):
        super().__init__(message)
        self.message, self.span, self.hint = message, span, hint
        #: the name, for an unknown name
        self.unknown = unknown


def describe_dim(dim: Dim) -> str:
    """A dimension in words: ``a length``, ``an area``, ``a plain number``, ``mm3``."""
    named = {_NONE: "a plain number", _LENGTH: "a length", _AREA: "an area", _ANGLE: "an angle"}
    if dim in named:
        return named[dim]
    parts = []
    for base, e in zip(("mm", "deg"), dim):
        if e:
            parts.append(base if e == 1 else f"{base}^{e}")
    return "mm-and-deg dimension " + "*".join(parts) if len(parts) > 1 else f"dimension {parts[0]}"


def _shown(v: Value) -> str:
    unit = _MODEL_UNIT.get(v.dim)
    return fmt_number(v.value) + (f" {unit}" if unit else "")


def evaluate(e: ast.Expr, env: dict[str, Value], later: dict[str, ast.LetStmt] | None = None) -> Value:
    """Evaluate an expression tree with the named values ``env``.

    ``later`` holds the ``let`` statements after this point of the file, so that a name used
    before its ``let`` gets a message saying so.

    Raises
    ------
    EvalError
        Unknown name or function, wrong dimension, division by zero, ``sqrt`` of a negative value.

    Notes
    -----
    Linear in the size of the expression.

    Examples
    --------
    >>> from textile_dsl.language.parser import parse_syntax
    >>> q = parse_syntax("textile t { cell sqrt(2 mm * 8 mm) x 1 }").statements[0].x
    >>> evaluate(q.expr, {})
    Value(value=4.0, dim=(Fraction(1, 1), Fraction(0, 1)))
    """
    if isinstance(e, ast.NumberExpr):
        if e.unit is None:
            return Value(e.value, _NONE)
        return Value(e.value * UNIT_FACTORS[e.unit.text], _UNIT_DIM[UNIT_DIMENSION[e.unit.text]])
    if isinstance(e, ast.RefExpr):
        name = e.name.text
        if name in env:
            return env[name]
        if name in CONSTANTS:
            return Value(CONSTANTS[name], _NONE)
        if later and name in later:
            at = later[name].span
            raise EvalError(
                f"'{name}' is used before its 'let' (at {at.line}:{at.column})",
                e.span,
                "move the 'let' above its first use",
            )
        known = list(env) + list(CONSTANTS)
        raise EvalError(
            f"unknown name '{name}'",
            e.span,
            hint=suggest(name, known)
            or (
                f"named values so far: {', '.join(env)}"
                if env
                else "define it first, e.g. 'let pitch = 2.5 mm'"
            ),
            unknown=name,
        )
    if isinstance(e, ast.GroupExpr):
        inner = evaluate(e.inner, env, later)
        if e.unit is None:
            return inner
        if inner.dim != _NONE:
            raise EvalError(
                f"'{e.unit.text}' after '( ... )' needs a plain number inside, but it is {describe_dim(inner.dim)}",
                e.unit.span,
                "drop the unit, or the unit inside the parentheses",
            )
        u = e.unit.text
        return Value(inner.value * UNIT_FACTORS[u], _UNIT_DIM[UNIT_DIMENSION[u]])
    if isinstance(e, ast.UnaryExpr):
        v = evaluate(e.operand, env, later)
        return Value(-v.value, v.dim) if e.op == "-" else v
    if isinstance(e, ast.CallExpr):
        return _call(e, evaluate(e.argument, env, later))
    assert isinstance(e, ast.BinaryExpr)
    a, b = evaluate(e.left, env, later), evaluate(e.right, env, later)
    if e.op in "+-":
        if a.dim != b.dim:
            verb = "add" if e.op == "+" else "subtract"
            raise EvalError(
                f"cannot {verb} {describe_dim(a.dim)} ({_shown(a)}) and {describe_dim(b.dim)} ({_shown(b)})",
                e.span,
                "both sides of '+' and '-' need the same dimension: give each number its unit, e.g. '1 mm'",
            )
        return Value(a.value + b.value if e.op == "+" else a.value - b.value, a.dim)
    if e.op == "*":
        return Value(a.value * b.value, (a.dim[0] + b.dim[0], a.dim[1] + b.dim[1]))
    if b.value == 0:
        raise EvalError("division by zero", e.right.span, f"the divisor is 0 ({_shown(b)})")
    return Value(a.value / b.value, (a.dim[0] - b.dim[0], a.dim[1] - b.dim[1]))


def _call(e: ast.CallExpr, arg: Value) -> Value:
    fname = e.function.text
    if fname not in FUNCTIONS:
        raise EvalError(
            f"unknown function '{fname}'",
            e.function.span,
            suggest(fname, FUNCTIONS) or f"the functions are {', '.join(FUNCTIONS)}",
        )
    if fname == "sqrt":
        if arg.value < 0:
            raise EvalError(f"sqrt of a negative value ({_shown(arg)})", e.span, "sqrt takes a value >= 0")
        return Value(math.sqrt(arg.value), (arg.dim[0] / 2, arg.dim[1] / 2))
    if arg.dim != _ANGLE:
        hint = (
            f"give the angle a unit, e.g. {fname}({fmt_number(arg.value)} deg) or {fname}({fmt_number(arg.value)} rad)"
            if arg.dim == _NONE
            else f"{fname} takes an angle, e.g. {fname}(45 deg)"
        )
        raise EvalError(f"{fname} takes an angle, not {describe_dim(arg.dim)}", e.argument.span, hint)
    r = math.radians(arg.value)
    if fname == "tan" and abs(math.cos(r)) < 1e-12:
        raise EvalError(
            f"tan({_shown(arg)}) is infinite", e.argument.span, "tan needs an angle away from 90 deg"
        )
    out = {"sin": math.sin, "cos": math.cos, "tan": math.tan}[fname](r)
    return Value(out, _NONE)


def _quantities(node, out: list[ast.Quantity]) -> None:
    """Every :class:`ast.Quantity` under ``node``, in field order (lets excluded)."""
    if isinstance(node, ast.Quantity):
        out.append(node)
        return
    if isinstance(node, (list, tuple)):
        for n in node:
            _quantities(n, out)
        return
    if isinstance(node, ast.Node) and not isinstance(node, (ast.LetStmt, ast.Expr)):
        for f in ast.node_fields(node):
            if f != "span":
                _quantities(getattr(node, f), out)


def _name_entries(node, env: dict[str, Value], later: dict[str, ast.LetStmt]) -> None:
    """Give the table entries under ``node`` that name a value (``let``, ``pi``) their quantity.

    A name that is no value (a misspelt ``over``) is left to the table checks, which suggest
    ``over``/``under``.
    """
    if isinstance(node, ast.Entry):
        if node.kind == "NAME" and node.quantity is None:
            if node.text in env or node.text in CONSTANTS or node.text in later:
                ref = ast.RefExpr(node.span, ast.Name(node.span, node.text))
                node.quantity = ast.Quantity(node.span, math.nan, node.text, None, expr=ref)
        return
    if isinstance(node, (list, tuple)):
        for n in node:
            _name_entries(n, env, later)
        return
    if isinstance(node, ast.Node) and not isinstance(node, (ast.LetStmt, ast.Expr, ast.Quantity)):
        for f in ast.node_fields(node):
            if f != "span":
                _name_entries(getattr(node, f), env, later)


def _store(ctx: CheckContext, q: ast.Quantity, v: Value) -> None:
    """Write an evaluated value into ``q`` (model unit of its dimension), or record why not."""
    if v.dim not in _MODEL_UNIT:
        ctx.error(
            f"'{q.text}' has {describe_dim(v.dim)}; a value of the language is a length, an area, "
            "an angle or a plain number",
            q.span,
            "check the '*' and '/' of the expression",
        )
        _fail(ctx, q)
        return
    if not math.isfinite(v.value) or abs(v.value) > MAX_ABS_NUMBER:
        ctx.error(f"{q.text} is too large (the limit is {MAX_ABS_NUMBER:g} in mm/deg/mm2)", q.span)
        _fail(ctx, q)
        return
    unit = _MODEL_UNIT[v.dim]
    q.value = v.value
    q.unit = ast.Name(q.span, unit) if unit is not None else None


def evaluate_tree(ctx: CheckContext) -> dict[str, Value]:
    """Evaluate the ``let`` statements and every expression of the file; the named values.

    Errors are recorded in ``ctx``; a quantity that could not be evaluated gets ``failed``
    set, and the checks that read it skip it silently (its error is already reported).
    A ``let`` inside a genus block (or an ``alternate`` block) is scoped: it applies to the
    rest of that block only, and may not reuse a name already defined outside it.

    Notes
    -----
    Linear in the size of the file.
    """
    scoped: dict[str, tuple[str, SourceSpan]] = {}  # the lets of genus blocks, for hints
    for st in ctx.tree.statements:
        if isinstance(st, ast.GenusNode):
            for inner in st.statements:
                if isinstance(inner, ast.LetStmt):
                    scoped.setdefault(inner.name.text, (st.name.text, inner.span))
    env = _evaluate_block(ctx, ctx.tree.statements, {}, {}, {}, scoped)
    ctx.value_names = list(env)
    return env


def _evaluate_block(
    ctx: CheckContext,
    statements: list,
    outer: dict[str, Value],
    outer_later: dict[str, ast.LetStmt],
    outer_defined: dict[str, ast.LetStmt],
    scoped: dict[str, tuple[str, SourceSpan]],
) -> dict[str, Value]:
    """Evaluate one block's statements in order; the named values at its end (outer ones too)."""
    env = dict(outer)
    later = dict(outer_later)
    for st in reversed([st for st in statements if isinstance(st, ast.LetStmt)]):
        later[st.name.text] = st
    defined = dict(outer_defined)
    for st in statements:
        if isinstance(st, ast.LetStmt):
            _evaluate_let(ctx, st, env, later, defined, scoped)
            continue
        if isinstance(st, ast.GenusNode):  # its own scope: lets inside apply to the block only
            _evaluate_block(ctx, st.statements, env, later, defined, scoped)
            continue
        if isinstance(st, ast.AlternateStmt):
            for v in st.variants:
                _evaluate_block(ctx, v.statements, env, later, defined, scoped)
            continue
        _name_entries(st, env, later)
        qs: list[ast.Quantity] = []
        _quantities(st, qs)
        for q in qs:
            if q.expr is None or q.failed or not math.isnan(q.value):
                continue
            cause = _failed_ref(q.expr, env, later)
            if cause is not None:
                _fail(ctx, q, cause)
                continue
            try:
                _store(ctx, q, evaluate(q.expr, env, later))
            except EvalError as exc:
                ctx.error(exc.message, exc.span, _hint(exc, scoped))
                _fail(ctx, q)
    return env


def _evaluate_let(
    ctx: CheckContext,
    st: ast.LetStmt,
    env: dict[str, Value],
    later: dict[str, ast.LetStmt],
    defined: dict[str, ast.LetStmt],
    scoped: dict[str, tuple[str, SourceSpan]],
) -> None:
    """Evaluate one ``let`` into ``env`` (or record why not)."""
    name = st.name.text
    if later.get(name) is st:
        del later[name]
    if name in defined:
        first = defined[name].span
        ctx.error(
            f"'{name}' is already defined",
            st.name.span,
            f"first defined at {first.line}:{first.column}; a named value is defined once",
        )
        return
    if name in CONSTANTS or name in FUNCTIONS:
        ctx.error(f"'{name}' is a built-in name and cannot be redefined", st.name.span)
        return
    defined[name] = st
    cause = _failed_ref(st.value.expr, env, later) if st.value.expr is not None else None
    if cause is not None:
        _fail(ctx, st.value, cause)
        later[name] = st
        return
    try:
        env[name] = _value_of(st.value, env, later)
        if env[name].value != env[name].value or abs(env[name].value) == math.inf:
            raise EvalError(f"'{name}' is not a finite number", st.value.span)
    except EvalError as exc:
        ctx.error(exc.message, exc.span, _hint(exc, scoped))
        env.pop(name, None)
        _fail(ctx, st.value)
        later[name] = st  # a failed let: its uses are skipped below, not "unknown"


def _hint(exc: EvalError, scoped: dict[str, tuple[str, SourceSpan]]) -> str | None:
    """The hint of an evaluation error; for a name of another genus block, where it is defined."""
    if exc.unknown is None or exc.unknown not in scoped:
        return exc.hint
    genus, at = scoped[exc.unknown]
    return (
        f"'{exc.unknown}' is defined inside genus '{genus}' (at {at.line}:{at.column}), for that "
        "block only: define it at the textile level to use it here"
    )


def _value_of(q: ast.Quantity, env: dict[str, Value], later: dict[str, ast.LetStmt]) -> Value:
    """The value of a ``let``: an expression, or a plain number with its written unit."""
    if q.expr is not None:
        return evaluate(q.expr, env, later)
    if q.unit is None:
        return Value(q.value, _NONE)
    return Value(q.value * UNIT_FACTORS[q.unit.text], _UNIT_DIM[UNIT_DIMENSION[q.unit.text]])


def _fail(ctx: CheckContext, q: ast.Quantity, cause: ast.Quantity | None = None) -> None:
    """Mark ``q`` failed; the checks that read it re-record its error (the last one, or ``cause``'s)."""
    q.failed = True
    err = ctx.failures.get(id(cause)) if cause is not None else (ctx.errors[-1] if ctx.errors else None)
    if err is not None:
        ctx.failures[id(q)] = err


def _failed_ref(e: ast.Expr, env: dict[str, Value], later: dict[str, ast.LetStmt]) -> ast.Quantity | None:
    """The value of a failed ``let`` that ``e`` names (its error is already reported), or None."""
    if isinstance(e, ast.RefExpr):
        st = later.get(e.name.text)
        if e.name.text not in env and st is not None and st.value.failed:
            return st.value
        return None
    for f in ast.node_fields(e):
        sub = getattr(e, f)
        if isinstance(sub, ast.Expr):
            found = _failed_ref(sub, env, later)
            if found is not None:
                return found
    return None
