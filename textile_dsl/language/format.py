"""Canonical layout of ``.tex`` source text (``textile-dsl fmt``), comments kept.

:func:`format_source` re-lays out the tokens of a file: one statement per line, two spaces of
indentation per block, single spaces between words, none inside brackets or around ``/`` and
``*``, statement separators (``;`` and ``,`` between statements) dropped, long lists and tables
filled up to :data:`WIDTH` characters and aligned under their opening bracket (a long profile's
``input`` curve on lines of its own under its target curve).  Comments stay
where they were relative to the tokens (a trailing comment stays on its line, a comment line
before a statement stays before it); a blank line between statements is kept (several become one).

Only whitespace and statement separators change, and both are meaningless in the grammar, so
the formatted file compiles to the same architecture; formatting is idempotent.  The layout is
computed from the lark parse tree (statement boundaries) and the lexer's tokens with their
positions; comments are read from the gaps between tokens, which hold only whitespace and
comments.

Examples
--------
>>> print(format_source("textile t{cell 4 mm x 4 mm;thickness 0.3 # thin\\n genus w{direction x;tows 2}}"))
textile t {
  cell 4 mm x 4 mm
  thickness 0.3  # thin
  genus w {
    direction x
    tows 2
  }
}
<BLANKLINE>
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from lark import Token, Tree

from textile_dsl.language.parser import get_lark, parse_syntax

__all__ = ["WIDTH", "INDENT", "format_source"]

#: Longest line the layout fills lists and tables to (a single long token may exceed it).
WIDTH = 100
#: Indentation of one block level.
INDENT = "  "

_BLOCKS = ("genus", "genus_like", "genus_group")
_NO_SPACE_BEFORE = {"COMMA", "SEMICOLON", "COLON", "RBRACKET", "RPAR", "SLASH", "STAR"}
_NO_SPACE_AFTER = {"LBRACKET", "LPAR", "SLASH", "STAR"}
_VALUE_END = {"NUMBER", "NAME", "RPAR", "MM", "UM", "MM2", "UM2", "DEG", "RAD"}
_COMMENT = re.compile(r"#[^\n]*")


@dataclass
class _Comment:
    text: str
    own_line: bool  # on a line of its own (else trailing the token before it)
    blank_before: bool  # a blank line before it


@dataclass
class _Unit:
    """One output line group: a statement, a block header or a closing brace, at a depth."""

    tokens: list[Token]
    depth: int
    #: comment lines before the unit
    before: list[_Comment] = field(default_factory=list)
    #: a blank line right before the unit's first token (after its comment lines, if any)
    blank_before: bool = False


def _leaves(node: Tree) -> list[Token]:
    return list(node.scan_values(lambda v: isinstance(v, Token)))


def _join(
    tokens: list[Token], comments: dict[int, list[_Comment]], indent: str, cont: str
) -> list[tuple[str, str]]:
    """Lay out the tokens of one unit as (code, trailing comment) lines; a comment inside it ends a line."""
    lines: list[tuple[str, str]] = []
    cur = indent
    fresh = True
    prev: Token | None = None
    prev_unary = False
    for tok in tokens:
        t = tok.type
        if not fresh and prev is not None:
            space = not (
                t in _NO_SPACE_BEFORE
                or prev.type in _NO_SPACE_AFTER
                or (t == "LPAR" and prev.type == "NAME")  # a function call
                or (prev.type in ("MINUS", "PLUS") and prev_unary)
                or (t == "RBRACE" and prev.type == "LBRACE")
            )
            cur += " " if space else ""
        prev_unary = t in ("MINUS", "PLUS") and (prev is None or prev.type not in _VALUE_END)
        cur += str(tok)
        fresh = False
        prev = tok
        for c in comments.get(id(tok), []):
            if c.own_line:
                if cur.strip():
                    lines.append((cur, ""))
                lines.append((cont + c.text, ""))
            elif cur.strip():
                lines.append((cur, c.text))
            else:  # a second trailing comment after the same token
                lines.append((cont + c.text, ""))
            cur, fresh = cont, True
    if cur.strip():
        lines.append((cur, ""))
    return lines


def _outside_strings(line: str):
    """``(i, ch, depth)`` for every character of ``line`` outside string literals.

    ``depth`` is the bracket depth (``[`` and ``(``) after ``ch``; a string's quotes and
    contents are skipped.  Linear in the length of the line.
    """
    depth = 0
    in_string = False
    for i, ch in enumerate(line):
        if ch == '"':
            in_string = not in_string
        if in_string:
            continue
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        yield i, ch, depth


def _fill(line: str) -> list[str]:
    """Break a long line after the commas of its first outermost list, aligned under its '['."""
    if len(line) <= WIDTH:
        return [line]
    open_col = -1
    cuts: list[int] = []
    for i, ch, depth in _outside_strings(line):
        if ch == "[" and depth == 1 and open_col < 0:
            open_col = i
        elif ch in "])" and depth == 0 and open_col >= 0:
            break
        elif ch == "," and depth == 1 and open_col >= 0:
            cuts.append(i + 1)
    if not cuts:
        return [line]
    pad = " " * (open_col + 1)
    bounds = [0] + cuts + [len(line)]
    pieces = [line[a:b] for a, b in zip(bounds, bounds[1:])]
    out = [pieces[0]]
    for piece in pieces[1:]:
        if len(out[-1]) + len(piece) <= WIDTH:
            out[-1] += piece
        else:
            out.append(pad + piece.lstrip())
    return [o.rstrip() for o in out]


def _split_input(line: str, cont: str) -> list[str]:
    """A long ``profile ... [...] input [...]`` line as two: the target, then ``input`` on a line of its own.

    Only a line too long for :data:`WIDTH` whose outermost list is followed by ``input`` is split;
    each part is then filled by :func:`_fill`.
    """
    if len(line) <= WIDTH:
        return [line]
    for i, ch, depth in _outside_strings(line):
        if ch == " " and depth == 0 and line.startswith(" input ", i) and line[:i].endswith("]"):
            return _fill(line[:i]) + _fill(cont + line[i + 1 :])
    return _fill(line)


def format_source(text: str, filename: str = "<string>") -> str:
    """The canonical layout of ``text`` (a whole ``.tex`` file), ending in one newline.

    Raises
    ------
    DSLSyntaxError
        The text does not parse (nothing is formatted).

    Notes
    -----
    Linear in the length of the text.
    """
    text = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    parse_syntax(text, filename)  # the same positioned errors as every other command
    lark = get_lark()
    textiles = [c for c in lark.parse(text).children if isinstance(c, Tree)]

    units: list[_Unit] = []

    def walk(block: Tree, depth: int) -> None:
        toks = _leaves(block)
        lbrace = next(t for t in toks if t.type == "LBRACE")
        units.append(_Unit([t for t in toks if (t.start_pos or 0) <= (lbrace.start_pos or 0)], depth))
        for c in block.children:
            if not isinstance(c, Tree) or c.data == "name":
                continue
            if c.data in _BLOCKS:
                walk(c, depth + 1)
            else:
                units.append(_Unit(_leaves(c), depth + 1))
        units.append(_Unit([toks[-1]], depth))  # the closing brace

    for textile in textiles:
        walk(textile, 0)
    first_of = {id(u.tokens[0]): u for u in units}
    kept = sorted((t for u in units for t in u.tokens), key=lambda t: t.start_pos or 0)
    inline: dict[int, list[_Comment]] = {}  # comments that end a line inside a unit, by token
    tail: list[_Comment] = []
    prev: Token | None = None
    stream: list[Token | None] = [*kept, None]
    for tok in stream:
        start = len(text) if tok is None else (tok.start_pos or 0)
        gap = text[(prev.end_pos or 0) if prev is not None else 0 : start]
        comments: list[_Comment] = []
        last = 0
        for m in _COMMENT.finditer(gap):
            before = gap[last : m.start()]
            comments.append(
                _Comment(m.group(0).rstrip(), prev is None or "\n" in before, before.count("\n") >= 2)
            )
            last = m.end()
        blank = gap[last:].count("\n") >= 2
        trail = [c for c in comments if not c.own_line]
        own = [c for c in comments if c.own_line]
        if trail:
            assert prev is not None
            inline.setdefault(id(prev), []).extend(trail)
        if tok is None:
            tail = own
        elif id(tok) in first_of:
            u = first_of[id(tok)]
            u.before, u.blank_before = own, blank
        elif own:
            assert prev is not None
            inline.setdefault(id(prev), []).extend(own)
        prev = tok
    out: list[str] = []
    for i, u in enumerate(units):
        indent = INDENT * u.depth
        closing = i > 0 and len(u.tokens) == 1 and u.tokens[0].type == "RBRACE"
        after_open = i > 0 and units[i - 1].tokens[-1].type == "LBRACE"
        for j, c in enumerate(u.before):
            if c.blank_before and out and not (after_open and j == 0):
                out.append("")
            out.append((INDENT * (u.depth + 1) if closing else indent) + c.text)
        if u.blank_before and out and not closing and not (after_open and not u.before):
            out.append("")
        lines = _join(u.tokens, inline, indent, indent + INDENT * 2)
        if len(lines) == 1:
            code, comment = lines[0]
            lines = [(piece, "") for piece in _split_input(code, indent + INDENT)]
            lines[-1] = (lines[-1][0], comment)
        out.extend(code + ("  " + comment if comment else "") for code, comment in lines)
    for c in tail:
        if c.blank_before:
            out.append("")
        out.append(c.text)
    return "\n".join(out) + "\n"
