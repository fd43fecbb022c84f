"""Typed syntax nodes of a ``.tex`` architecture file.

:mod:`textile_dsl.language.parser` turns the lark parse tree into these nodes; every
node keeps the :class:`~textile_dsl.errors.SourceSpan` it was written at, so
that :mod:`textile_dsl.language.validate` can point every semantic error at the exact
place in the file.  Nothing here is validated: numbers keep their written
units, names may be unknown, tables may be ragged.
"""

from __future__ import annotations

from typing import Any

from textile_dsl.errors import SourceSpan

__all__ = [
    "Node",
    "Name",
    "Quantity",
    "UnitsStmt",
    "CellStmt",
    "ThicknessStmt",
    "DirectionStmt",
    "ScalarStmt",
    "PhasesStmt",
    "SectionItem",
    "SectionStmt",
    "Point",
    "ProfileStmt",
    "ProfileInput",
    "StochasticItem",
    "StochasticStmt",
    "GenusNode",
    "Entry",
    "Row",
    "Table",
    "PatternSpec",
    "CrossingNode",
    "CorrelationNode",
    "MaterialItem",
    "MaterialDef",
    "MatrixStmt",
    "GenusMaterialStmt",
    "TextileNode",
    "Expr",
    "NumberExpr",
    "RefExpr",
    "CallExpr",
    "UnaryExpr",
    "BinaryExpr",
    "GroupExpr",
    "LetStmt",
    "CellBiasStmt",
    "Variant",
    "AlternateStmt",
    "PlyStmt",
    "expr_text",
    "node_fields",
    "replace",
]

#: default of a list field: a new empty list for each node (as ``field(default_factory=list)``)
_FACTORY: Any = object()


class Node:
    """Base of all syntax nodes: ``span`` is where the construct was written.

    The nodes are plain classes with a written-out ``__init__`` (they were
    dataclasses: compiling their generated methods at import cost 78 M instructions against 40 M
    now, about 2 % of a unit cell's start-up; issue 13).  They keep the dataclasses' behaviour: ``__init__`` with
    the fields in order (parents' first), equality of the same class field by field, unhashable,
    ``Name(span=..., text='w')`` as repr; :func:`node_fields` and :func:`replace` stand for
    ``dataclasses.fields`` and ``dataclasses.replace``.
    """

    span: SourceSpan
    _fields: tuple[str, ...] = ("span",)

    def __init__(self, span: SourceSpan) -> None:
        self.span = span

    def __eq__(self, other: object) -> bool:
        if other.__class__ is self.__class__:
            return tuple(getattr(self, f) for f in self._fields) == tuple(
                getattr(other, f) for f in self._fields
            )
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable, compared by value: unhashable, as a dataclass

    def __repr__(self) -> str:
        return f"{type(self).__qualname__}({', '.join(f'{f}={getattr(self, f)!r}' for f in self._fields)})"


class Name(Node):
    """An identifier (genus name, variable name, pattern name)."""

    text: str
    _fields: tuple[str, ...] = ("span", "text")

    def __init__(self, span: SourceSpan, text: str) -> None:
        self.span = span
        self.text = text


class Quantity(Node):
    """A number as written, with its optional unit (``2.0 mm``, ``10``), or an expression.

    A plain number keeps its written ``value``, ``text`` and ``unit``.  For an expression
    (``2*pitch/sin(45 deg)``) ``expr`` holds its tree and ``text`` its source; validation
    evaluates it first (:mod:`textile_dsl.language.validate.expressions`), setting ``value`` in
    model units and ``unit`` to the model unit of its dimension (None for a plain number),
    or ``failed`` when the evaluation reported an error.
    """

    value: float
    text: str
    unit: Name | None
    expr: Expr | None
    failed: bool
    _fields: tuple[str, ...] = ("span", "value", "text", "unit", "expr", "failed")

    def __init__(
        self,
        span: SourceSpan,
        value: float,
        text: str,
        unit: Name | None = None,
        expr: Expr | None = None,
        failed: bool = False,
    ) -> None:
        self.span = span
        self.value = value
        self.text = text
        self.unit = unit
        self.expr = expr
        self.failed = failed


class UnitsStmt(Node):
    """``units mm deg``: default units of unitless numbers."""

    units: list[Name]
    _fields: tuple[str, ...] = ("span", "units")

    def __init__(self, span: SourceSpan, units: list[Name]) -> None:
        self.span = span
        self.units = units


class CellStmt(Node):
    """``cell LX x LY``: the in-plane periods of the unit cell."""

    x: Quantity
    y: Quantity
    _fields: tuple[str, ...] = ("span", "x", "y")

    def __init__(self, span: SourceSpan, x: Quantity, y: Quantity) -> None:
        self.span = span
        self.x = x
        self.y = y


class ThicknessStmt(Node):
    """``thickness T``: nominal thickness of the textile."""

    value: Quantity
    _fields: tuple[str, ...] = ("span", "value")

    def __init__(self, span: SourceSpan, value: Quantity) -> None:
        self.span = span
        self.value = value


class DirectionStmt(Node):
    """``direction x | y | ANGLE``; ``axis`` is "x"/"y" or None for an angle."""

    axis: str | None
    angle: Quantity | None
    keyword: Name
    _fields: tuple[str, ...] = ("span", "axis", "angle", "keyword")

    def __init__(self, span: SourceSpan, axis: str | None, angle: Quantity | None, keyword: Name) -> None:
        self.span = span
        self.axis = axis
        self.angle = angle
        self.keyword = keyword


class ScalarStmt(Node):
    """``tows|spacing|offset|period|phase|shift VALUE`` inside a genus."""

    keyword: Name
    value: Quantity
    _fields: tuple[str, ...] = ("span", "keyword", "value")

    def __init__(self, span: SourceSpan, keyword: Name, value: Quantity) -> None:
        self.span = span
        self.keyword = keyword
        self.value = value


class PhasesStmt(Node):
    """``phases [p0, p1, ...] UNIT?``: explicit along-tow phases of the tows of a cell."""

    keyword: Name
    values: list[Quantity]
    unit: Name | None
    _fields: tuple[str, ...] = ("span", "keyword", "values", "unit")

    def __init__(self, span: SourceSpan, keyword: Name, values: list[Quantity], unit: Name | None) -> None:
        self.span = span
        self.keyword = keyword
        self.values = values
        self.unit = unit


class SectionItem(Node):
    """``area A`` / ``aspect AR`` / ``angle THETA`` inside a ``section`` statement."""

    key: Name
    value: Quantity
    _fields: tuple[str, ...] = ("span", "key", "value")

    def __init__(self, span: SourceSpan, key: Name, value: Quantity) -> None:
        self.span = span
        self.key = key
        self.value = value


class SectionStmt(Node):
    """``section area .. aspect .. angle ..``: constant section profiles."""

    keyword: Name
    items: list[SectionItem]
    _fields: tuple[str, ...] = ("span", "keyword", "items")

    def __init__(self, span: SourceSpan, keyword: Name, items: list[SectionItem]) -> None:
        self.span = span
        self.keyword = keyword
        self.items = items


class Point(Node):
    """``s: value`` of a tabulated profile."""

    s: Quantity
    value: Quantity
    _fields: tuple[str, ...] = ("span", "s", "value")

    def __init__(self, span: SourceSpan, s: Quantity, value: Quantity) -> None:
        self.span = span
        self.s = s
        self.value = value


class ProfileInput(Node):
    """``input ([s: v, ...] | v)`` after a profile's target curve: the generator's input curve."""

    keyword: Name
    points: list[Point] | None
    constant: Quantity | None
    _fields: tuple[str, ...] = ("span", "keyword", "points", "constant")

    def __init__(
        self, span: SourceSpan, keyword: Name, points: list[Point] | None, constant: Quantity | None
    ) -> None:
        self.span = span
        self.keyword = keyword
        self.points = points
        self.constant = constant


class ProfileStmt(Node):
    """``profile VAR [period P] ([s: v, ...] | v) [input ([s: v, ...] | v)]``.

    ``points`` / ``constant`` are the measured target curve; ``input``, when written, the curve
    the generator is given instead (docs/language.md, "Targets and generator inputs").
    """

    keyword: Name
    variable: Name
    period: Quantity | None
    points: list[Point] | None
    constant: Quantity | None
    input: ProfileInput | None
    _fields: tuple[str, ...] = ("span", "keyword", "variable", "period", "points", "constant", "input")

    def __init__(
        self,
        span: SourceSpan,
        keyword: Name,
        variable: Name,
        period: Quantity | None,
        points: list[Point] | None,
        constant: Quantity | None,
        input: ProfileInput | None = None,
    ) -> None:
        self.span = span
        self.keyword = keyword
        self.variable = variable
        self.period = period
        self.points = points
        self.constant = constant
        self.input = input


class StochasticItem(Node):
    """``sigma S [input SI]`` / ``zeta Z [input ZI]`` inside a ``stochastic`` statement.

    ``value`` is the measured target; ``input`` (with its keyword ``input_keyword``), when
    written, the value the generator is given instead.
    """

    key: Name
    value: Quantity
    input: Quantity | None
    input_keyword: Name | None
    _fields: tuple[str, ...] = ("span", "key", "value", "input", "input_keyword")

    def __init__(
        self,
        span: SourceSpan,
        key: Name,
        value: Quantity,
        input: Quantity | None = None,
        input_keyword: Name | None = None,
    ) -> None:
        self.span = span
        self.key = key
        self.value = value
        self.input = input
        self.input_keyword = input_keyword


class StochasticStmt(Node):
    """``stochastic VAR sigma S zeta Z``."""

    keyword: Name
    variable: Name
    items: list[StochasticItem]
    _fields: tuple[str, ...] = ("span", "keyword", "variable", "items")

    def __init__(self, span: SourceSpan, keyword: Name, variable: Name, items: list[StochasticItem]) -> None:
        self.span = span
        self.keyword = keyword
        self.variable = variable
        self.items = items


GenusStatement = DirectionStmt | ScalarStmt | PhasesStmt | SectionStmt | ProfileStmt | StochasticStmt


class PathStmt(Node):
    """``path SHAPE [clearance C]``: how a derived z path is drawn (docs/language.md)."""

    keyword: Name
    shape: Name
    clearance: Quantity | None
    items: list[Name]  # every item keyword, for duplicate checks
    _fields: tuple[str, ...] = ("span", "keyword", "shape", "clearance", "items")

    def __init__(
        self,
        span: SourceSpan,
        keyword: Name,
        shape: Name,
        clearance: Quantity | None = None,
        items: list[Name] = _FACTORY,
    ) -> None:
        self.span = span
        self.keyword = keyword
        self.shape = shape
        self.clearance = clearance
        self.items = [] if items is _FACTORY else items


class LayersStmt(Node):
    """``layers A > B > C [gap G]``: a through-thickness stack of straight layers, top first."""

    keyword: Name
    names: list[Name]
    gap: Quantity | None
    items: list[Name]
    _fields: tuple[str, ...] = ("span", "keyword", "names", "gap", "items")

    def __init__(
        self,
        span: SourceSpan,
        keyword: Name,
        names: list[Name],
        gap: Quantity | None = None,
        items: list[Name] = _FACTORY,
    ) -> None:
        self.span = span
        self.keyword = keyword
        self.names = names
        self.gap = gap
        self.items = [] if items is _FACTORY else items


class GenusNode(Node):
    """``genus NAME { ... }``."""

    name: Name
    statements: list
    #: ``genus NAME like BASE { ... }``: the template genus
    like: Name | None
    #: ``genus a, b, c { ... }``: every name of the shared block (this genus is one of them)
    group: list[Name] | None
    _fields: tuple[str, ...] = ("span", "name", "statements", "like", "group")

    def __init__(
        self,
        span: SourceSpan,
        name: Name,
        statements: list = _FACTORY,
        like: Name | None = None,
        group: list[Name] | None = None,
    ) -> None:
        self.span = span
        self.name = name
        self.statements = [] if statements is _FACTORY else statements
        self.like = like
        self.group = group


class Entry(Node):
    """One entry of a crossing table as written (``over``, ``under``, ``1``, ``n - 1``, a typo...).

    ``quantity`` is the number an entry of kind ``NUMBER`` or ``EXPR`` stands for (evaluated
    with the other expressions first); a ``NAME`` entry that names a ``let`` value gets one
    when the expressions are evaluated, a misspelt ``over`` keeps None.
    """

    text: str
    kind: str  # "OVER", "UNDER", "NUMBER", "EXPR" or "NAME"
    quantity: Quantity | None
    _fields: tuple[str, ...] = ("span", "text", "kind", "quantity")

    def __init__(self, span: SourceSpan, text: str, kind: str, quantity: Quantity | None = None) -> None:
        self.span = span
        self.text = text
        self.kind = kind
        self.quantity = quantity


class Row(Node):
    entries: list[Entry]
    _fields: tuple[str, ...] = ("span", "entries")

    def __init__(self, span: SourceSpan, entries: list[Entry]) -> None:
        self.span = span
        self.entries = entries


class Table(Node):
    """``[[over, under], [under, over]]``."""

    rows: list[Row]
    _fields: tuple[str, ...] = ("span", "rows")

    def __init__(self, span: SourceSpan, rows: list[Row]) -> None:
        self.span = span
        self.rows = rows


class PatternSpec(Node):
    """``pattern NAME [n (/ n)*] [table] [move M] [left|right]``."""

    name: Name
    numbers: list[Quantity]
    table: Table | None
    move: Quantity | None
    direction: Name | None
    options: list[Name]  # every option keyword as written, for duplicate checks
    text: str  # the pattern as written, e.g. "twill 2/1 right"
    _fields: tuple[str, ...] = ("span", "name", "numbers", "table", "move", "direction", "options", "text")

    def __init__(
        self,
        span: SourceSpan,
        name: Name,
        numbers: list[Quantity],
        table: Table | None,
        move: Quantity | None,
        direction: Name | None,
        options: list[Name],
        text: str,
    ) -> None:
        self.span = span
        self.name = name
        self.numbers = numbers
        self.table = table
        self.move = move
        self.direction = direction
        self.options = options
        self.text = text


class CrossingNode(Node):
    """``crossings A/B TABLE``, ``crossings A/B pattern ...`` or ``crossings A over|under B``."""

    a: Name
    b: Name
    table: Table | None
    pattern: PatternSpec | None
    relation: Name | None  # over / under for a blanket rule
    _fields: tuple[str, ...] = ("span", "a", "b", "table", "pattern", "relation")

    def __init__(
        self,
        span: SourceSpan,
        a: Name,
        b: Name,
        table: Table | None = None,
        pattern: PatternSpec | None = None,
        relation: Name | None = None,
    ) -> None:
        self.span = span
        self.a = a
        self.b = b
        self.table = table
        self.pattern = pattern
        self.relation = relation


class CorrelationNode(Node):
    """``correlation A/B VAR COEFFICIENT``."""

    a: Name
    b: Name
    variable: Name
    coefficient: Quantity
    _fields: tuple[str, ...] = ("span", "a", "b", "variable", "coefficient")

    def __init__(self, span: SourceSpan, a: Name, b: Name, variable: Name, coefficient: Quantity) -> None:
        self.span = span
        self.a = a
        self.b = b
        self.variable = variable
        self.coefficient = coefficient


class MaterialItem(Node):
    """One constant of a material block (``E1 230 GPa``) or a reference (``fibre t300``)."""

    key: Name
    value: Quantity | None
    ref: Name | None
    _fields: tuple[str, ...] = ("span", "key", "value", "ref")

    def __init__(
        self, span: SourceSpan, key: Name, value: Quantity | None = None, ref: Name | None = None
    ) -> None:
        self.span = span
        self.key = key
        self.value = value
        self.ref = ref


class MaterialDef(Node):
    """``material NAME { KEY VALUE ... }`` (issue 11)."""

    name: Name
    items: list[MaterialItem]
    _fields: tuple[str, ...] = ("span", "name", "items")

    def __init__(self, span: SourceSpan, name: Name, items: list[MaterialItem] = _FACTORY) -> None:
        self.span = span
        self.name = name
        self.items = [] if items is _FACTORY else items


class MatrixStmt(Node):
    """``matrix NAME``: the textile's matrix material."""

    name: Name
    _fields: tuple[str, ...] = ("span", "name")

    def __init__(self, span: SourceSpan, name: Name) -> None:
        self.span = span
        self.name = name


class GenusMaterialStmt(Node):
    """``material NAME`` inside a genus: the material of its tows."""

    name: Name
    _fields: tuple[str, ...] = ("span", "name")

    def __init__(self, span: SourceSpan, name: Name) -> None:
        self.span = span
        self.name = name


class TextileNode(Node):
    """The whole file: ``textile NAME { ... }`` (the last textile of the file; earlier ones in ``local``)."""

    name: Name
    statements: list
    source: str
    file: str
    #: textiles written before this one in the same file, which ``ply ... use NAME`` may stack
    local: list[TextileNode]
    _fields: tuple[str, ...] = ("span", "name", "statements", "source", "file", "local")

    def __init__(
        self,
        span: SourceSpan,
        name: Name,
        statements: list = _FACTORY,
        source: str = "",
        file: str = "<string>",
        local: list[TextileNode] = _FACTORY,
    ) -> None:
        self.span = span
        self.name = name
        self.statements = [] if statements is _FACTORY else statements
        self.source = source
        self.file = file
        self.local = [] if local is _FACTORY else local


# ---------------------------------------------------------------------------- expressions


class Expr(Node):
    """Base of the expression nodes of a :class:`Quantity` or a ``let``."""

    _fields: tuple[str, ...] = ("span",)


class NumberExpr(Expr):
    """A number with its optional unit inside an expression."""

    value: float
    text: str
    unit: Name | None
    _fields: tuple[str, ...] = ("span", "value", "text", "unit")

    def __init__(self, span: SourceSpan, value: float, text: str, unit: Name | None = None) -> None:
        self.span = span
        self.value = value
        self.text = text
        self.unit = unit


class RefExpr(Expr):
    """A named value (``pitch``) or the constant ``pi``."""

    name: Name
    _fields: tuple[str, ...] = ("span", "name")

    def __init__(self, span: SourceSpan, name: Name) -> None:
        self.span = span
        self.name = name


class CallExpr(Expr):
    """``sqrt(..)``, ``sin(..)``, ``cos(..)``, ``tan(..)``."""

    function: Name
    argument: Expr
    _fields: tuple[str, ...] = ("span", "function", "argument")

    def __init__(self, span: SourceSpan, function: Name, argument: Expr) -> None:
        self.span = span
        self.function = function
        self.argument = argument


class UnaryExpr(Expr):
    """``-x`` or ``+x``."""

    op: str
    operand: Expr
    _fields: tuple[str, ...] = ("span", "op", "operand")

    def __init__(self, span: SourceSpan, op: str, operand: Expr) -> None:
        self.span = span
        self.op = op
        self.operand = operand


class BinaryExpr(Expr):
    """``a + b``, ``a - b``, ``a * b``, ``a / b``."""

    op: str
    left: Expr
    right: Expr
    _fields: tuple[str, ...] = ("span", "op", "left", "right")

    def __init__(self, span: SourceSpan, op: str, left: Expr, right: Expr) -> None:
        self.span = span
        self.op = op
        self.left = left
        self.right = right


class GroupExpr(Expr):
    """``( ... )`` with an optional unit after it (``(pi/4) rad``)."""

    inner: Expr
    unit: Name | None
    _fields: tuple[str, ...] = ("span", "inner", "unit")

    def __init__(self, span: SourceSpan, inner: Expr, unit: Name | None = None) -> None:
        self.span = span
        self.inner = inner
        self.unit = unit


class LetStmt(Node):
    """``let NAME = VALUE``: a named value for the expressions after it."""

    name: Name
    value: Quantity
    _fields: tuple[str, ...] = ("span", "name", "value")

    def __init__(self, span: SourceSpan, name: Name, value: Quantity) -> None:
        self.span = span
        self.name = name
        self.value = value


class CellBiasStmt(Node):
    """``cell bias ANGLE spacing S [tows N]``: the cell of a +-ANGLE bias lattice of spacing S."""

    angle: Quantity
    spacing: Quantity
    tows: Quantity | None
    _fields: tuple[str, ...] = ("span", "angle", "spacing", "tows")

    def __init__(
        self, span: SourceSpan, angle: Quantity, spacing: Quantity, tows: Quantity | None = None
    ) -> None:
        self.span = span
        self.angle = angle
        self.spacing = spacing
        self.tows = tows


class Variant(Node):
    """One ``{ ... }`` block of an ``alternate`` statement: overrides for some tows."""

    statements: list
    _fields: tuple[str, ...] = ("span", "statements")

    def __init__(self, span: SourceSpan, statements: list = _FACTORY) -> None:
        self.span = span
        self.statements = [] if statements is _FACTORY else statements


class AlternateStmt(Node):
    """``alternate [{...}, {...}]``: tow k of the genus takes the overrides of block k mod n."""

    keyword: Name
    variants: list[Variant]
    _fields: tuple[str, ...] = ("span", "keyword", "variants")

    def __init__(self, span: SourceSpan, keyword: Name, variants: list[Variant]) -> None:
        self.span = span
        self.keyword = keyword
        self.variants = variants


class PlyStmt(Node):
    """``ply NAME use SOURCE [shift DX, DY] [rotate ANGLE] [nest D]``.

    ``source`` is a bundled name, a textile of the same file (a :class:`Name`) or a quoted file
    path (``quoted`` is True; ``source.text`` is the path without quotes).
    """

    name: Name
    source: Name
    quoted: bool
    shift: tuple[Quantity, Quantity] | None
    rotate: Quantity | None
    nest: Quantity | None
    options: list[Name]
    _fields: tuple[str, ...] = ("span", "name", "source", "quoted", "shift", "rotate", "nest", "options")

    def __init__(
        self,
        span: SourceSpan,
        name: Name,
        source: Name,
        quoted: bool,
        shift: tuple[Quantity, Quantity] | None = None,
        rotate: Quantity | None = None,
        nest: Quantity | None = None,
        options: list[Name] = _FACTORY,
    ) -> None:
        self.span = span
        self.name = name
        self.source = source
        self.quoted = quoted
        self.shift = shift
        self.rotate = rotate
        self.nest = nest
        self.options = [] if options is _FACTORY else options


def expr_text(e: Expr) -> str:
    """An expression in the canonical spelling ``fmt`` writes (``2*pitch/sin(45 deg) - 1 mm``).

    Messages quote expressions this way, so they do not depend on the layout of the file.
    """
    if isinstance(e, NumberExpr):
        return e.text + (f" {e.unit.text}" if e.unit else "")
    if isinstance(e, RefExpr):
        return e.name.text
    if isinstance(e, CallExpr):
        return f"{e.function.text}({expr_text(e.argument)})"
    if isinstance(e, UnaryExpr):
        return e.op + expr_text(e.operand)
    if isinstance(e, GroupExpr):
        return f"({expr_text(e.inner)})" + (f" {e.unit.text}" if e.unit else "")
    assert isinstance(e, BinaryExpr)
    sep = f" {e.op} " if e.op in "+-" else e.op
    return expr_text(e.left) + sep + expr_text(e.right)


def node_fields(node: Node) -> tuple[str, ...]:
    """Names of the fields of ``node``, in order (``span`` first), as ``dataclasses.fields`` gave them.

    Examples
    --------
    >>> from textile_dsl.errors import SourceSpan
    >>> node_fields(Name(SourceSpan("f", 1, 1), "w"))
    ('span', 'text')
    """
    return type(node)._fields


def replace(node: Node, **changes: Any) -> Any:
    """A new node of the same class with ``changes`` applied (``dataclasses.replace``).

    Examples
    --------
    >>> from textile_dsl.errors import SourceSpan
    >>> sp = SourceSpan("f", 1, 1)
    >>> replace(Name(sp, "w"), text="v") == Name(sp, "v")
    True
    """
    unknown = set(changes) - set(node_fields(node))
    if unknown:
        raise TypeError(f"{type(node).__name__} has no field(s) {', '.join(sorted(unknown))}")
    return type(node)(**{f: changes.get(f, getattr(node, f)) for f in node_fields(node)})
