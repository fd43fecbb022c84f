"""Edit ``.tex`` source text at the spans the parser recorded, keeping every other byte.

Tools that write a changed architecture back into its file (``calibrate -o``, which writes the
generator's inputs beside the targets) replace or add values through the syntax tree of
:mod:`textile_dsl.language.ast`: every node carries the :class:`~textile_dsl.errors.SourceSpan`
it was written at, so an edit touches exactly the tokens
of one value (a number with its unit) or one statement, and comments, layout and all other
statements stay byte for byte.  There is no second parser of the language here: a grammar
change reaches these edits through :func:`~textile_dsl.language.parser.parse_syntax`.

Examples
--------
>>> from textile_dsl.language.parser import parse_syntax
>>> text = "textile t { cell 4 mm x 4 mm  # the cell\\n}"
>>> cell = parse_syntax(text).statements[0]
>>> apply_edits(text, [Edit(cell.x.span, "5 mm")])
'textile t { cell 5 mm x 4 mm  # the cell\\n}'
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from textile_dsl.errors import SourceSpan
from textile_dsl.language import ast

__all__ = [
    "Edit",
    "apply_edits",
    "find_genus",
    "find_profile",
    "find_stochastic",
    "inherits_from",
    "insert_before_close",
    "profile_input_edit",
    "span_offsets",
    "statement_owner",
    "stochastic_edits",
    "unshare_edits",
    "stochastic_input_edits",
]


@dataclass(frozen=True)
class Edit:
    """Replace the text of ``span`` by ``text`` (an insertion when the span is empty)."""

    span: SourceSpan
    text: str


def _line_starts(text: str) -> list[int]:
    starts = [0]
    pos = text.find("\n")
    while pos >= 0:
        starts.append(pos + 1)
        pos = text.find("\n", pos + 1)
    return starts


def span_offsets(text: str, span: SourceSpan) -> tuple[int, int]:
    """Character offsets ``[start, end)`` of a 1-based line/column span in ``text``.

    Examples
    --------
    >>> span_offsets("ab\\ncd", SourceSpan("f", 2, 1, 2, 3))
    (3, 5)
    """
    return _offsets(_line_starts(text), span)


def _offsets(starts: list[int], span: SourceSpan) -> tuple[int, int]:
    a = starts[span.line - 1] + span.column - 1
    end_line = span.end_line if span.end_line is not None else span.line
    end_col = span.end_column if span.end_column is not None else span.column
    return a, starts[end_line - 1] + end_col - 1


def _span_at(starts: list[int], file: str, offset: int) -> SourceSpan:
    line = bisect.bisect_right(starts, offset)
    col = offset - starts[line - 1] + 1
    return SourceSpan(file, line, col, line, col)


def apply_edits(text: str, edits: Iterable[Edit]) -> str:
    """``text`` with every edit applied (spans refer to the original text; they must not overlap).

    Raises
    ------
    ValueError
        If two edits overlap.

    Notes
    -----
    O(len(text) + number of edits).
    """
    starts = _line_starts(text)
    # ties (several insertions at one place) in the order of their text
    ranges = sorted((_offsets(starts, e.span), e.text) for e in edits)
    out = []
    pos = 0
    for (a, b), rep in ranges:
        if a < pos:
            raise ValueError(f"overlapping source edits at offset {a}")
        out.append(text[pos:a])
        out.append(rep)
        pos = b
    out.append(text[pos:])
    return "".join(out)


def find_genus(tree: ast.TextileNode, name: str) -> ast.GenusNode | None:
    """The first ``genus NAME { ... }`` block called ``name``."""
    return next((g for g in tree.statements if isinstance(g, ast.GenusNode) and g.name.text == name), None)


def find_stochastic(genus: ast.GenusNode, variable: str) -> ast.StochasticStmt | None:
    """The first ``stochastic VARIABLE ...`` statement of a genus block."""
    return next(
        (s for s in genus.statements if isinstance(s, ast.StochasticStmt) and s.variable.text == variable),
        None,
    )


def statement_owner(tree: ast.TextileNode, name: str, find, variable: str) -> ast.GenusNode | None:
    """The genus block whose statement of ``variable`` genus ``name`` uses: its own, else its template's.

    ``find(block, variable)`` is the statement a block writes, or None (:func:`find_profile`,
    :func:`find_stochastic`).
    The ``like`` chain is followed from genus ``name``; None when no block of the chain writes
    it (the genus takes the default) or the genus is not in the source.

    Notes
    -----
    O(chain length x blocks); a template cycle (refused by the parser) ends the walk.
    """
    seen: set[str] = set()
    node = find_genus(tree, name)
    while node is not None and node.name.text not in seen:
        if find(node, variable) is not None:
            return node
        seen.add(node.name.text)
        node = find_genus(tree, node.like.text) if node.like is not None else None
    return None


def inherits_from(tree: ast.TextileNode, name: str, template: str, find, variable: str) -> bool:
    """Whether genus ``name`` takes its statement of ``variable`` through genus ``template``.

    True when ``template`` is on the ``like`` chain of ``name`` and no block before it on the
    chain (``name``'s own included) writes the statement (``find(block, variable)``): a line
    given to ``template`` (edited or added) would then change ``name`` too.

    Notes
    -----
    O(chain length x blocks).
    """
    node = find_genus(tree, name)
    seen = {name}
    while node is not None and find(node, variable) is None and node.like is not None:
        node = find_genus(tree, node.like.text)
        if node is None or node.name.text in seen:
            return False
        if node.name.text == template:
            return True
        seen.add(node.name.text)
    return False


def unshare_edits(text: str, tree: ast.TextileNode, names: Iterable[str]) -> list[Edit]:
    """Edits giving each of ``names`` that a shared block declares a block of its own.

    ``genus a, b, c { ... }`` becomes ``genus a { ... }`` followed by ``genus b like a { }``
    and ``genus c like a { }``: the same genera, in the same order, with the same statements
    (a template genus starts from every statement of its template), so the file means the same,
    but each genus can now be given values of its own (``calibrate`` writes per genus).

    Examples
    --------
    >>> from textile_dsl.language.parser import parse_syntax
    >>> text = "textile t {\\n  genus a, b { direction x }\\n}"
    >>> print(apply_edits(text, unshare_edits(text, parse_syntax(text), ["b"])))
    textile t {
      genus a { direction x }
      genus b like a { }
    }

    Notes
    -----
    Linear in the number of statements.
    """
    wanted = set(names)
    edits: list[Edit] = []
    done: set[str] = set()
    starts = _line_starts(text)
    for g in tree.statements:
        if not isinstance(g, ast.GenusNode) or not g.group or len(g.group) < 2:
            continue
        first, rest = g.group[0], g.group[1:]
        if first.text in done or not wanted & {n.text for n in g.group}:
            continue
        done.add(first.text)
        last = g.group[-1].span
        head = SourceSpan(first.span.file, first.span.line, first.span.column, last.end_line, last.end_column)
        edits.append(Edit(head, first.text))
        a, end = _offsets(starts, g.span)
        indent = " " * (a - (text.rfind("\n", 0, a) + 1))
        more = "".join(f"\n{indent}genus {n.text} like {first.text} {{ }}" for n in rest)
        edits.append(Edit(_span_at(starts, g.span.file, end), more))
    return edits


def find_profile(genus: ast.GenusNode, variable: str) -> ast.ProfileStmt | None:
    """The first ``profile VARIABLE ...`` statement of a genus block."""
    return next(
        (s for s in genus.statements if isinstance(s, ast.ProfileStmt) and s.variable.text == variable), None
    )


def _stochastic_items(tree: ast.TextileNode, values, found: set):
    """``(item, replacement)`` of every ``stochastic`` item that ``values`` names; the
    ``(genus, variable)`` keys met are added to ``found``."""
    for g in tree.statements:
        if not isinstance(g, ast.GenusNode):
            continue
        for st in g.statements:
            if not isinstance(st, ast.StochasticStmt):
                continue
            key = (g.name.text, st.variable.text)
            if key not in values:
                continue
            found.add(key)
            for it in st.items:
                rep = values[key].get(it.key.text)
                if rep is not None:
                    yield it, rep


def stochastic_edits(
    tree: ast.TextileNode, values: Mapping[tuple[str, str], Mapping[str, str]]
) -> tuple[list[Edit], set[tuple[str, str]]]:
    """Edits replacing the values of ``stochastic`` items, and the ``(genus, variable)`` keys found.

    Parameters
    ----------
    tree : ast.TextileNode
        The parsed source.
    values : mapping
        ``(genus, variable) -> {item: replacement}``, items ``"sigma"`` / ``"zeta"``: the written
        value (number and unit, if any) of that item is replaced by the replacement text.

    Notes
    -----
    Linear in the number of statements.
    """
    found: set = set()
    edits = [Edit(it.value.span, rep) for it, rep in _stochastic_items(tree, values, found)]
    return edits, found


def insert_before_close(text: str, genus: ast.GenusNode, line: str) -> Edit:
    """An edit adding ``line`` (no newline) as the last line of a genus block, before its ``}``.

    The line goes at the start of the line of the closing brace when the brace starts its line
    (after indentation); otherwise it is put on a line of its own just before the brace.
    """
    starts = _line_starts(text)
    _, end = _offsets(starts, genus.span)
    brace = end - 1  # the span ends after the '}'
    line_start = text.rfind("\n", 0, brace) + 1
    before = text[line_start:brace]
    if before.strip():
        indent = before[: len(before) - len(before.lstrip(" \t"))]
        gap = line_start + len(before.rstrip(" \t"))  # the blanks before the brace become the new line
        a, b = _span_at(starts, genus.span.file, gap), _span_at(starts, genus.span.file, brace)
        span = SourceSpan(a.file, a.line, a.column, b.line, b.column)
        return Edit(span, "\n" + line + "\n" + indent)
    return Edit(_span_at(starts, genus.span.file, line_start), line + "\n")


def _point(span: SourceSpan) -> SourceSpan:
    """The empty span at the end of ``span`` (an insertion point)."""
    line = span.end_line if span.end_line is not None else span.line
    col = span.end_column if span.end_column is not None else span.column
    return SourceSpan(span.file, line, col, line, col)


def stochastic_input_edits(
    tree: ast.TextileNode, values: Mapping[tuple[str, str], Mapping[str, str]]
) -> tuple[list[Edit], set[tuple[str, str]]]:
    """Edits writing the generator's input beside each target of ``stochastic`` items.

    Parameters
    ----------
    tree : ast.TextileNode
        The parsed source.
    values : mapping
        ``(genus, variable) -> {item: input text}``, items ``"sigma"`` / ``"zeta"``: an item that
        already has an ``input`` gets that value replaced; one without gets ``input TEXT`` added
        right after its target value (``sigma 0.034 mm`` -> ``sigma 0.034 mm input 0.041 mm``).
        The target values are not touched.

    Returns
    -------
    (edits, found)
        ``found``: the ``(genus, variable)`` keys that have a ``stochastic`` statement.

    Examples
    --------
    >>> from textile_dsl.language.parser import parse_syntax
    >>> text = "textile t { genus w { stochastic z sigma 0.03 mm zeta 3 mm } }"
    >>> edits, _ = stochastic_input_edits(parse_syntax(text), {("w", "z"): {"sigma": "0.04 mm"}})
    >>> apply_edits(text, edits)
    'textile t { genus w { stochastic z sigma 0.03 mm input 0.04 mm zeta 3 mm } }'

    Notes
    -----
    Linear in the number of statements.
    """
    found: set = set()
    edits = [
        Edit(it.input.span, rep) if it.input is not None else Edit(_point(it.value.span), " input " + rep)
        for it, rep in _stochastic_items(tree, values, found)
    ]
    return edits, found


def profile_input_edit(text: str, stmt: ast.ProfileStmt, body: str) -> Edit:
    """An edit giving a ``profile`` statement the input curve ``body`` (``input [...]`` or ``input V``).

    An existing ``input`` part is replaced; otherwise ``body`` goes on a new line after the
    statement's target values, indented two more spaces than the statement (the target curve
    is not touched).
    """
    if stmt.input is not None:
        return Edit(stmt.input.span, body)
    starts = _line_starts(text)
    a, _ = _offsets(starts, stmt.span)
    line_start = text.rfind("\n", 0, a) + 1
    indent = " " * (a - line_start + 2)
    return Edit(_point(stmt.span), "\n" + indent + body)
