"""Parse ``.tex`` architecture files: text -> lark tree -> typed syntax nodes -> :class:`Architecture`.

The grammar is ``grammar/textile.lark`` (packaged as ``textile_dsl/_data/grammar``),
an LALR(1) grammar whose keywords and punctuation are all named terminals.  The
lark parser is built once per process (:func:`get_lark`), and loaded from a per-user
cache when an earlier process built it (:mod:`textile_dsl.language.grammar_cache`).  Syntax errors are translated from
lark's exceptions into :class:`~textile_dsl.errors.DSLSyntaxError` with plain
messages that use the terminals' display text (``';'``, ``'tows'``), never token
names; semantic checks live in :mod:`textile_dsl.language.validate`.
"""

from __future__ import annotations

import difflib
import functools
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

from textile_dsl._util import bundled_architecture, bundled_names, resource_dir
from textile_dsl.errors import DSLError, DSLSyntaxError, SourceSpan
from textile_dsl.language import ast
from textile_dsl.language.grammar_cache import cached_architecture, cached_lark, cached_syntax

if TYPE_CHECKING:
    from lark import Lark, Token, Tree
    from lark.exceptions import (
        LarkError,
        UnexpectedCharacters,
        UnexpectedEOF,
        UnexpectedInput,
        UnexpectedToken,
    )

    from textile_dsl.language.model import Architecture

__all__ = [
    "parse_architecture",
    "parse_syntax",
    "architecture_from_syntax",
    "read_source",
    "get_lark",
    "grammar_path",
    "display_names",
    "MAX_SOURCE_BYTES",
]

#: Largest source file accepted (bytes); bigger inputs are refused before parsing.
MAX_SOURCE_BYTES = 5_000_000

#: Display text of the terminals that are not a literal string; the literal ones show as ``'text'``.
_NAMED_TERMINALS: dict[str, str] = {
    "NAME": "a name",
    "NUMBER": "a number",
    "$END": "end of file",
}

#: Statement keywords, in the order they are suggested in messages.
_TOP_STATEMENTS = (
    "GENUS",
    "CELL",
    "THICKNESS",
    "UNITS",
    "CROSSINGS",
    "CORRELATION",
    "MATERIAL",
    "MATRIX",
)
_GENUS_STATEMENTS = (
    "DIRECTION",
    "TOWS",
    "SPACING",
    "OFFSET",
    "PERIOD",
    "PHASE",
    "SHIFT",
    "PHASES",
    "SECTION",
    "PROFILE",
    "STOCHASTIC",
    "MATERIAL",
    "PATH",
)
#: Operators of expressions: not listed where an expression could simply go on.
_OPERATORS = {"PLUS", "MINUS", "STAR", "SLASH"}
#: Keywords of the extended constructs (templates, per-tow variation, let, plies): not listed
#: among the expected tokens when the core language has others there.
_QUIET = {"LIKE", "ALTERNATE", "LET", "PLY"}
_UNITS = ("MM", "UM", "MM2", "UM2", "DEG", "RAD", "MPA", "GPA")
_PUNCT_ORDER = ("SEMICOLON", "RBRACE", "RBRACKET", "COMMA", "COLON", "SLASH", "LBRACE", "LBRACKET")
#: The form of each statement, shown as a hint for an error inside it.
_FORMS = {
    "TEXTILE": "'textile <name> { ... }'",
    "UNITS": "'units mm deg' (mm or um, deg or rad, mm2 or um2)",
    "CELL": "'cell <lx> x <ly>' or 'cell bias <angle> spacing <s> [tows <n>]', e.g. 'cell 4 mm x 4 mm'",
    "THICKNESS": "'thickness <t>', e.g. 'thickness 0.3 mm'",
    "GENUS": "'genus <name> { direction ...; tows ...; ... }'",
    "DIRECTION": "'direction x', 'direction y' or 'direction <angle>', e.g. 'direction 60 deg'",
    "TOWS": "'tows <n>', e.g. 'tows 4'",
    "SPACING": "'spacing <s>', e.g. 'spacing 1.5 mm'",
    "OFFSET": "'offset <rho>', e.g. 'offset 0.75 mm'",
    "PERIOD": "'period <p>', e.g. 'period 12 mm'",
    "PHASE": "'phase <f>', e.g. 'phase 0 mm'",
    "SHIFT": "'shift <d>', e.g. 'shift 3 mm'",
    "PHASES": "'phases [<f0>, <f1>, ...] <unit>', e.g. 'phases [0, 3, 9, 6] mm'",
    "SECTION": "'section area <a> aspect <ar> angle <theta>', e.g. 'section area 0.12 mm2 aspect 10'",
    "PROFILE": "'profile <variable> [period <p>] [<s>: <value>, ...]' or 'profile <variable> <value>', "
    "optionally followed by 'input [...]' (the generator's curve), e.g. 'profile z [0: 0.1, 2: -0.1]'",
    "STOCHASTIC": "'stochastic <variable> sigma <s> [input <s_in>] zeta <z> [input <z_in>]', "
    "e.g. 'stochastic z sigma 0.034 mm zeta 3.65 mm'",
    "CROSSINGS": "'crossings A/B [[over, under], ...]', 'crossings A over B' or 'crossings A/B pattern plain'",
    "PATH": "'path plateau' or 'path smooth', optionally 'clearance <c>', e.g. 'path smooth clearance 0.01 mm'",
    "LAYERS": "'layers <top> > <next> > ... [gap <g>]', e.g. 'layers w1 > stuffer > w2 gap 0.02 mm'",
    "CORRELATION": "'correlation A/B <variable> <coefficient>', e.g. 'correlation warp/weft z 0.5'",
    "LET": "'let <name> = <value>', e.g. 'let pitch = 2.5 mm' or 'let cell_x = 2*pitch/sin(45 deg)'",
    "ALTERNATE": "'alternate [{...}, {...}]': tow k takes the statements of block k mod n, "
    "e.g. 'alternate [{}, {section area 0.2 mm2}]'",
    "PLY": "'ply <name> use <bundled name or \"file.tex\"> [shift <dx>, <dy>] [rotate <angle>] [nest <d>]', "
    "e.g. 'ply p2 use plain_weave shift 1 mm, 1 mm'",
}
#: Tokens of the extended constructs that, out of place, are reported as the stray character
#: they start with (with the hint they had before expressions and plies existed).
_CHARACTER_TOKENS = {
    "EQUALS": "write 'spacing 2.0', not 'spacing = 2.0' ('=' only follows the name of a 'let')",
    "STRING": "names and numbers are written without quotes (quotes only hold the file of a 'ply ... use')",
    "LPAR": "lists and tables use square brackets: [0: 0.1, 2: -0.1]",
    "RPAR": "lists and tables use square brackets: [0: 0.1, 2: -0.1]",
}
#: Words people write for units the language does not have.
_UNIT_LIKE = {
    "m",
    "cm",
    "nm",
    "in",
    "inch",
    "inches",
    "ft",
    "mil",
    "micron",
    "microns",
    "mum",
    "degree",
    "degrees",
    "radian",
    "radians",
    "grad",
    "mm^2",
    "mmsq",
    "sqmm",
    "mm3",
    "um3",
    "km",
}


def grammar_path() -> Path:
    """Path of the packaged ``textile.lark``."""
    return resource_dir("grammar") / "textile.lark"


def _bind_lark() -> None:
    """Bind lark's names in this module, on the first parse: lark is imported only when a file is
    parsed, not when its syntax tree comes from the cache (:func:`_parse_file`; issue 13)."""
    global Lark, Token, Tree, LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
    from lark import Lark, Token, Tree
    from lark.exceptions import (
        LarkError,
        UnexpectedCharacters,
        UnexpectedEOF,
        UnexpectedInput,
        UnexpectedToken,
    )


@functools.cache
def get_lark(strict: bool = False) -> Lark:
    """The LALR parser for the language, built once per ``strict`` flag.

    ``strict=True`` makes lark refuse shift/reduce conflicts and terminal
    collisions (needs the ``interegular`` package); the tests build it that way.
    """
    _bind_lark()
    text = grammar_path().read_text(encoding="utf-8")
    options = {"parser": "lalr", "lexer": "basic", "propagate_positions": True, "maybe_placeholders": False}
    if strict:  # the tests' check of conflicts and collisions: always built, never cached
        parser = Lark(text, strict=True, **options)
    else:  # built once per installation and user, then loaded (language/grammar_cache.py)
        parser = cached_lark(text, **options)
    return parser


@functools.cache
def display_names() -> dict[str, str]:
    """Display text of every terminal of the grammar, as messages show it (``SEMICOLON`` -> ``';'``).

    Computed from the grammar once, on first use; building the parser changes no module state.

    Examples
    --------
    >>> display_names()["SEMICOLON"], display_names()["NAME"]
    ("';'", 'a name')
    """
    names = dict(_NAMED_TERMINALS)
    for term in get_lark().terminals:
        if term.name not in names and term.pattern.type == "str":
            names[term.name] = f"'{term.pattern.value}'"
    return names


# ---------------------------------------------------------------------------- input


def read_source(path_or_text, filename: str | None = None) -> tuple[str, str]:
    """Return ``(text, filename)`` for a path, a bare bundled name or source text.

    Text is recognised by containing a newline or ``{``; a bare name such as
    ``plain_weave`` resolves to the bundled ``architectures/plain_weave.tex``.
    Undecodable, oversized or missing files raise :class:`DSLError`.
    """
    if isinstance(path_or_text, bytes):
        return _decode(path_or_text, filename or "<bytes>"), filename or "<bytes>"
    if isinstance(path_or_text, str) and (
        "\n" in path_or_text or "{" in path_or_text or not path_or_text.lstrip("\ufeff").strip()
    ):
        if len(path_or_text) > MAX_SOURCE_BYTES:
            raise DSLSyntaxError(
                f"source text is too long ({len(path_or_text)} characters; the limit is {MAX_SOURCE_BYTES})"
            )
        return path_or_text.lstrip("\ufeff"), filename or "<string>"
    if not isinstance(path_or_text, (str, os.PathLike)):
        raise DSLError(f"expected a path or source text, not {type(path_or_text).__name__}")
    path = Path(path_or_text)
    if not path.is_file():
        bundled = None
        if path.parent == Path(".") and path.suffix in ("", ".tex"):
            try:
                bundled = bundled_architecture(path.name)
            except FileNotFoundError:
                bundled = None
        if bundled is None:
            try:
                names = bundled_names()
            except FileNotFoundError:
                names = []
            close = difflib.get_close_matches(path.stem, names, n=1)
            hint = (
                f"did you mean '{close[0]}'?"
                if close
                else (f"bundled architectures: {', '.join(names)}" if names else None)
            )
            raise DSLError(f"no such architecture file: '{path_or_text}'", hint=hint)
        path = bundled
    try:
        size = path.stat().st_size
        if size > MAX_SOURCE_BYTES:
            raise DSLSyntaxError(
                f"file is too large ({size} bytes; the limit is {MAX_SOURCE_BYTES})",
                SourceSpan(str(filename or path), 1, 1),
                "an architecture file is a few kilobytes: is this the right file? (a generated "
                "specimen.npz, a mesh or a data file is not an architecture)",
            )
        data = path.read_bytes()
    except OSError as exc:
        raise DSLError(f"cannot read '{path}': {exc.strerror or exc}") from None
    name = filename or str(path)
    return _decode(data, name), name


def _decode(data: bytes, name: str) -> str:
    if data.startswith(b"PK\x03\x04"):  # a zip archive: specimen.npz / topology.npz given as the .tex file
        raise DSLError(
            f"{name} is a zip archive (a specimen.npz or topology.npz?), not a .tex architecture file",
            hint="give the .tex file or a bundled name; an .npz embeds its source as "
            "'architecture_source', and the plot commands accept a specimen.npz",
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        col = exc.start - (before.rfind(b"\n") + 1) + 1
        raise DSLSyntaxError(
            f"file is not UTF-8 text (byte 0x{data[exc.start]:02x} cannot be decoded)",
            SourceSpan(name, line, col),
            hint="save the file as UTF-8; .tex architecture files are plain text",
        ) from None
    return text.lstrip("\ufeff")


# ---------------------------------------------------------------------------- syntax


def parse_syntax(text: str, filename: str = "<string>") -> ast.TextileNode:
    """Parse source text into an :class:`ast.TextileNode` (syntax only, no semantic checks).

    Raises
    ------
    DSLSyntaxError
        With a plain message naming the expected tokens by their display text.
    """
    if not text.strip() or all(
        line.strip().startswith("#") or not line.strip() for line in text.splitlines()
    ):
        raise DSLSyntaxError(
            "the file is empty: expected 'textile <name> { ... }'",
            SourceSpan(filename, 1, 1),
            hint="a .tex file holds one textile, e.g. 'textile plain_weave { cell 4 mm x 4 mm ... }'",
            source=text,
        )
    lark = get_lark()  # binds lark's names (_bind_lark)
    try:
        tree = lark.parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(exc, text, filename) from None
    except LarkError as exc:  # pragma: no cover - defensive: any other lark failure is still a DSL error
        raise DSLSyntaxError(f"cannot parse: {exc}", SourceSpan(filename, 1, 1), source=text) from None
    except RecursionError:  # pragma: no cover - the grammar has no deep nesting
        raise DSLSyntaxError("input is nested too deeply", SourceSpan(filename, 1, 1), source=text) from None
    textiles = [c for c in tree.children if isinstance(c, Tree)]
    builder = _Builder(text, filename)
    nodes = [builder.textile(t) for t in textiles]
    main = nodes[-1]  # the file's textile; the ones before it are plies it may use by name
    main.local = nodes[:-1]
    used = {
        st.source.text
        for node in nodes
        for st in node.statements
        if isinstance(st, ast.PlyStmt) and not st.quoted
    }
    for node, after in zip(nodes, nodes[1:]):
        if node.name.text not in used:  # a textile nothing stacks: the file simply goes on too long
            sp = after.span
            raise DSLSyntaxError(
                "expected end of file after '}', found 'textile'",
                SourceSpan(filename, sp.line, sp.column, sp.line, sp.column + len("textile")),
                hint=f"a file holds one textile; one written before it must be a ply of it "
                f"('ply p1 use {node.name.text}')",
                source=text,
            )
    return main


def _lex_prefix(text: str) -> list[Token]:
    """Tokens of ``text`` as far as it can be lexed."""
    out: list[Token] = []
    try:
        for tok in get_lark().lex(text):
            out.append(tok)
    except LarkError:
        pass
    return out


def _describe_token(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type == "NAME":
        return f"name '{tok.value}'"
    if tok.type == "NUMBER":
        return f"number {tok.value}"
    return f"'{tok.value}'"


def _shown(tok: Token) -> str:
    """A token as quoted in "after ..." (numbers and names bare, keywords and punctuation quoted)."""
    return str(tok.value) if tok.type in ("NUMBER", "NAME") else f"'{tok.value}'"


def _describe_expected(expected) -> str:
    """Turn a set of terminal names into a readable list, collapsing long sets."""
    exp = set(expected)
    if {"PLUS", "MINUS", "STAR"} <= exp and len(exp - _OPERATORS) > 0:
        # an expression (or the number's unit) could go on: name what ends the statement instead
        exp -= _OPERATORS | {"LPAR"} | set(_UNITS)
    if len(exp - _QUIET) > 0:
        if "LIKE" in exp:
            exp.discard("COMMA")  # 'genus a, b {' and 'genus a like b {' are not what is missing
        exp -= _QUIET
    if {"NUMBER", "LPAR", "MINUS"} <= exp:
        exp -= {"LPAR", "MINUS", "PLUS", "NAME"}  # where a value starts: "a number" says it
    parts: list[str] = []
    for t in _PUNCT_ORDER:
        if t in exp:
            parts.append(display_names().get(t, t))
    if "SEMICOLON" in exp and "COMMA" in exp and "','" in parts and len(parts) > 1:
        parts.remove("','")  # ',' is a separator like ';': do not list both
    for group in (_GENUS_STATEMENTS, _TOP_STATEMENTS):
        present = [t for t in group if t in exp]
        if len(present) >= 3:
            shown = ", ".join(display_names().get(t, t) for t in present[:3])
            parts.append(f"a statement such as {shown}, ...")
            exp -= set(group)
            if group is _GENUS_STATEMENTS:
                exp -= {"AREA", "ASPECT", "ANGLE"}  # more items of a 'section': covered by the "..."
    units = [t for t in _UNITS if t in exp]
    if len(units) >= 3:
        parts.append("a unit (" + ", ".join(display_names().get(t, t) for t in units[:4]) + ", ...)")
        exp -= set(_UNITS)
    rest = sorted(t for t in exp if t not in _PUNCT_ORDER)
    names = [display_names().get(t, t) for t in rest if t not in ("NAME", "NUMBER", "$END")]
    for t in ("NAME", "NUMBER"):
        if t in rest:
            names.insert(0, display_names()[t])
    if len(names) > 6:  # a name position with the soft keywords: just say "a name"
        names = [n for n in names if not n.startswith("'")] or names[:3]
    parts.extend(names)
    if "$END" in exp:
        parts.append("end of file")
    if not parts:
        return "something else"
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + " or " + parts[-1]


def _span_of(tok: Token, filename: str) -> SourceSpan:
    line = tok.line or 1
    col = tok.column or 1
    end_line = tok.end_line or line
    end_col = tok.end_column or col + max(1, len(str(tok)))
    return SourceSpan(filename, line, col, end_line, end_col)


def _open_blocks(tokens: list[Token]) -> list[tuple[str, str, Token]]:
    """Stack of blocks still open at the end of ``tokens``: (kind, name, brace token)."""
    stack: list[tuple[str, str, Token]] = []
    for idx, tok in enumerate(tokens):
        if tok.type == "LBRACE":
            kind, name = "block", ""
            if idx >= 2 and tokens[idx - 2].type in ("GENUS", "TEXTILE"):
                kind, name = tokens[idx - 2].value, tokens[idx - 1].value
            stack.append((kind, name, tokens[idx - 2] if idx >= 2 else tok))
        elif tok.type == "RBRACE" and stack:
            stack.pop()
    return stack


def _syntax_error(exc: UnexpectedInput, text: str, filename: str) -> DSLSyntaxError:
    if isinstance(exc, UnexpectedCharacters):
        pos = exc.pos_in_stream
        ch = text[pos] if pos is not None and 0 <= pos < len(text) else ""
        span = SourceSpan(filename, exc.line, exc.column, exc.line, exc.column + 1)
        shown = repr(ch) if (not ch.isprintable() or ch in "'\"") else f"'{ch}'"
        hint = None
        if ch in "\"'":
            hint = "names and numbers are written without quotes"
        elif ch == "=":
            hint = "write 'spacing 2.0', not 'spacing = 2.0'"
        elif ch == "(" or ch == ")":
            hint = "lists and tables use square brackets: [0: 0.1, 2: -0.1]"
        elif ch == "^" or ch == "²":
            hint = "write areas as 'mm2' or 'um2'"
        return DSLSyntaxError(f"unexpected character {shown}", span, hint=hint, source=text)

    tokens = _lex_prefix(text)
    tok = getattr(exc, "token", None)
    expected = set(getattr(exc, "expected", None) or ())
    ip = getattr(exc, "interactive_parser", None)
    if ip is not None:  # exact acceptable terminals (LALR state merging makes exc.expected too broad)
        try:
            expected = set(ip.accepts()) or expected
        except Exception:  # pragma: no cover - fall back to lark's own set
            pass
    if isinstance(exc, UnexpectedEOF) or tok is None or tok.type == "$END":
        stack = _open_blocks(tokens)
        last = tokens[-1] if tokens else None
        if last is not None:
            line, col = last.end_line or last.line or 1, last.end_column or last.column or 1
        else:
            line, col = 1, 1
        span = SourceSpan(filename, line, col, line, col + 1)
        if stack and ("RBRACE" in expected or not expected):
            kind, name, opener = stack[-1]
            what = f"{kind} '{name}'" if name else "block"
            msg = (
                f"unexpected end of file: '}}' missing to close {what} opened at "
                f"{opener.line}:{opener.column}"
            )
            return DSLSyntaxError(msg, span, hint="every '{' needs a matching '}'", source=text)
        after = f" after {_shown(last)}" if last is not None else ""
        return DSLSyntaxError(
            f"unexpected end of file: expected {_describe_expected(expected)}{after}", span, source=text
        )

    assert isinstance(exc, UnexpectedToken)
    span = _span_of(tok, filename)
    if tok.type in _CHARACTER_TOKENS:  # a stray '=', '"', '(' or ')': worded as before they were tokens
        ch = str(tok)[0]
        shown = repr(ch) if ch in "'\"" else f"'{ch}'"
        span = SourceSpan(filename, span.line, span.column, span.line, span.column + 1)
        return DSLSyntaxError(
            f"unexpected character {shown}", span, hint=_CHARACTER_TOKENS[tok.type], source=text
        )
    prev = None
    for t in tokens:
        if t.start_pos is not None and tok.start_pos is not None and t.start_pos < tok.start_pos:
            prev = t
        else:
            break
    hint = None
    # a number followed by a word that is not one of our units
    if (
        prev is not None
        and prev.type == "NUMBER"
        and tok.type == "NAME"
        and (
            tok.value.lower() in _UNIT_LIKE
            or difflib.get_close_matches(
                tok.value, ["mm", "um", "mm2", "um2", "deg", "rad"], n=1, cutoff=0.75
            )
        )
    ):
        return DSLSyntaxError(
            f"unknown unit '{tok.value}'",
            span,
            hint="units are mm, um (lengths), mm2, um2 (areas), deg, rad (angles)",
            source=text,
        )
    if (
        tok.type == "NAME"
        or tok.type in display_names()
        and display_names()[tok.type].startswith("'")
        and tok.value.isalpha()
    ):
        words = [
            display_names()[t].strip("'")
            for t in expected
            if t in display_names() and display_names()[t].startswith("'")
        ]
        close = difflib.get_close_matches(tok.value, words, n=1, cutoff=0.7)
        if close:
            hint = f"did you mean '{close[0]}'?"
    if hint is None and tok.type in _TOP_STATEMENTS:
        before = [
            t
            for t in tokens
            if t.start_pos is not None and tok.start_pos is not None and t.start_pos < tok.start_pos
        ]
        stack = _open_blocks(before)
        if stack and stack[-1][0] == "genus":
            _, gname, opener = stack[-1]
            hint = (
                f"'{tok.value}' cannot appear inside a genus: is a '}}' missing to close genus '{gname}' "
                f"opened at {opener.line}:{opener.column}?"
            )
    if hint is None and tok.type == "LBRACE" and prev is not None and prev.type in ("GENUS", "TEXTILE"):
        hint = f"'{prev.value}' needs a name before '{{'"
    if hint is None and "RBRACE" not in expected:  # inside a statement: show the statement's form
        kw = next(
            (
                t
                for t in reversed(tokens)
                if t.type in _FORMS
                and t.start_pos is not None
                and tok.start_pos is not None
                and t.start_pos < tok.start_pos
            ),
            None,
        )
        if kw is not None:
            hint = f"the form is {_FORMS[kw.type]}"
    if prev is None and re.search(r"^\s*\[\s*wif\s*\]", text, re.I | re.M):
        hint = (
            "this looks like a WIF weaving draft; convert it to an architecture first: "
            "textile-dsl import-wif DRAFT.wif -o DRAFT.tex"
        )
    where = f" after {_shown(prev)}" if prev is not None else " at the start of the file"
    msg = f"expected {_describe_expected(expected)}{where}, found {_describe_token(tok)}"
    return DSLSyntaxError(msg, span, hint=hint, source=text)


# ---------------------------------------------------------------------------- tree -> AST


class _Builder:
    """Turns the lark tree into :mod:`textile_dsl.language.ast` nodes (one method per rule)."""

    def __init__(self, text: str, filename: str):
        self.text = text
        self.file = filename

    def span(self, node) -> SourceSpan:
        if isinstance(node, Token):
            return _span_of(node, self.file)
        m = node.meta
        if getattr(m, "empty", True):
            return SourceSpan(self.file, 1, 1)
        return SourceSpan(self.file, m.line, m.column, m.end_line, m.end_column)

    def source_of(self, node) -> str:
        if isinstance(node, Token):
            return str(node)
        m = node.meta
        return " ".join(self.text[m.start_pos : m.end_pos].split())

    @staticmethod
    def _trees(node: Tree, data: str | None = None) -> list[Tree]:
        return [c for c in node.children if isinstance(c, Tree) and (data is None or c.data == data)]

    @staticmethod
    def _first_token(node: Tree) -> Token:
        """The first child of a rule whose first child is a terminal."""
        tok = node.children[0]
        assert isinstance(tok, Token)
        return tok

    @staticmethod
    def _tokens(node: Tree) -> list[Token]:
        return [c for c in node.children if isinstance(c, Token)]

    def name(self, node) -> ast.Name:
        tok = node.children[0] if isinstance(node, Tree) else node
        return ast.Name(self.span(tok), str(tok))

    def kw(self, tok: Token) -> ast.Name:
        return ast.Name(self.span(tok), str(tok))

    def number(self, tok: Token) -> ast.Quantity:
        try:
            value = float(tok)
        except ValueError:  # pragma: no cover - the NUMBER regex only matches floats
            value = float("nan")
        return ast.Quantity(self.span(tok), value, str(tok), None)

    def quantity(self, node: Tree) -> ast.Quantity:
        """A quantity: a plain (optionally signed) number with its unit, or an expression."""
        child = node.children[0]
        assert isinstance(child, Tree)
        sign = ""
        inner = child
        if child.data in ("neg", "pos") and isinstance(child.children[1], Tree):
            sign = "-" if child.data == "neg" else ""
            inner = child.children[1]
            if child.data == "pos":
                sign = "+"
        if inner.data == "num":
            tok = self._first_token(inner)
            q = self.number(tok)
            if sign:
                q.text = sign + q.text
                q.value = -q.value if sign == "-" else q.value
                q.span = self.span(child)
            units = self._trees(inner, "unit")
            if units:
                q.unit = self.name(units[0])
                q.span = self.span(child)
            return q
        e = self.expr(child)
        return ast.Quantity(self.span(child), float("nan"), ast.expr_text(e), None, expr=e)

    tight_quantity = quantity

    def expr(self, node: Tree) -> ast.Expr:
        """An expression tree (rules num, ref, call, group, neg, pos, add, sub, mul, div)."""
        span = self.span(node)
        kind = node.data
        if kind == "num":
            tok = self._first_token(node)
            units = self._trees(node, "unit")
            return ast.NumberExpr(
                span, self.number(tok).value, str(tok), self.name(units[0]) if units else None
            )
        if kind == "ref":
            return ast.RefExpr(span, self.name(self._first_token(node)))
        if kind == "call":
            return ast.CallExpr(span, self.name(self._first_token(node)), self.expr(self._trees(node)[0]))
        if kind == "group":
            trees = self._trees(node)
            units = [t for t in trees if t.data == "unit"]
            inner = [t for t in trees if t.data != "unit"][0]
            return ast.GroupExpr(span, self.expr(inner), self.name(units[0]) if units else None)
        if kind in ("neg", "pos"):
            return ast.UnaryExpr(span, "-" if kind == "neg" else "+", self.expr(self._trees(node)[0]))
        left, right = self._trees(node)
        op = {"add": "+", "sub": "-", "mul": "*", "div": "/"}[kind]
        return ast.BinaryExpr(span, op, self.expr(left), self.expr(right))

    def signed(self, toks: list[Token]) -> ast.Quantity:
        """A number with an optional sign token before it (``-1`` in a table or after 'move')."""
        q = self.number(toks[-1])
        if len(toks) > 1:
            q.text = str(toks[0]) + q.text
            q.value = -q.value if toks[0].type == "MINUS" else q.value
            q.span = SourceSpan(
                self.file, toks[0].line or 1, toks[0].column or 1, q.span.end_line, q.span.end_column
            )
        return q

    # -- top level
    def textile(self, node: Tree) -> ast.TextileNode:
        name = self.name(self._trees(node, "name")[0])
        stmts = []
        for child in self._trees(node):
            if child.data == "name":
                continue
            built = getattr(self, child.data)(child)
            stmts.extend(built if isinstance(built, list) else [built])
        return ast.TextileNode(self.span(node), name, stmts, source=self.text, file=self.file)

    def units_stmt(self, node: Tree) -> ast.UnitsStmt:
        return ast.UnitsStmt(self.span(node), [self.name(u) for u in self._trees(node, "unit")])

    def cell_stmt(self, node: Tree) -> ast.CellStmt:
        qx, qy = (self.quantity(q) for q in self._trees(node, "quantity"))
        return ast.CellStmt(self.span(node), qx, qy)

    def thickness_stmt(self, node: Tree) -> ast.ThicknessStmt:
        return ast.ThicknessStmt(self.span(node), self.quantity(self._trees(node, "quantity")[0]))

    # -- genus
    def genus(self, node: Tree) -> ast.GenusNode:
        name = self.name(self._trees(node, "name")[0])
        stmts = [getattr(self, c.data)(c) for c in self._trees(node) if c.data != "name"]
        return ast.GenusNode(self.span(node), name, stmts)

    def genus_like(self, node: Tree) -> ast.GenusNode:
        name, base = (self.name(n) for n in self._trees(node, "name"))
        stmts = [getattr(self, c.data)(c) for c in self._trees(node) if c.data != "name"]
        return ast.GenusNode(self.span(node), name, stmts, like=base)

    def genus_group(self, node: Tree) -> list[ast.GenusNode]:
        """``genus a, b { ... }``: one genus per name, all with the statements of the block."""
        names = [self.name(n) for n in self._trees(node, "name")]
        stmts = [getattr(self, c.data)(c) for c in self._trees(node) if c.data != "name"]
        return [ast.GenusNode(self.span(node), n, list(stmts), group=names) for n in names]

    def alternate_stmt(self, node: Tree) -> ast.AlternateStmt:
        variants = [
            ast.Variant(self.span(v), [getattr(self, c.data)(c) for c in self._trees(v)])
            for v in self._trees(node, "variant")
        ]
        return ast.AlternateStmt(self.span(node), self.kw(self._tokens(node)[0]), variants)

    def let_stmt(self, node: Tree) -> ast.LetStmt:
        name = [t for t in self._tokens(node) if t.type == "NAME"][0]
        return ast.LetStmt(self.span(node), self.name(name), self.quantity(self._trees(node, "quantity")[0]))

    def cell_bias(self, node: Tree) -> ast.CellBiasStmt:
        qs = [self.quantity(q) for q in self._trees(node, "quantity")]
        return ast.CellBiasStmt(self.span(node), qs[0], qs[1], qs[2] if len(qs) > 2 else None)

    def ply_stmt(self, node: Tree) -> ast.PlyStmt:
        names = self._trees(node, "name")
        strings = [t for t in self._tokens(node) if t.type == "STRING"]
        ply = ast.PlyStmt(self.span(node), self.name(names[0]), self.name(names[0]), False)
        if strings:
            tok = strings[0]
            ply.source, ply.quoted = ast.Name(self.span(tok), str(tok)[1:-1]), True
        else:
            ply.source = self.name(names[1])
        for opt in self._trees(node):
            if opt.data == "ply_shift":
                dx, dy = (self.quantity(q) for q in self._trees(opt, "quantity"))
                ply.shift = (dx, dy)
            elif opt.data == "ply_rotate":
                ply.rotate = self.quantity(self._trees(opt, "quantity")[0])
            elif opt.data == "ply_nest":
                ply.nest = self.quantity(self._trees(opt, "quantity")[0])
            else:
                continue
            ply.options.append(self.kw(self._first_token(opt)))
        return ply

    def direction_stmt(self, node: Tree) -> ast.DirectionStmt:
        toks = self._tokens(node)
        kw = self.kw(toks[0])
        qs = self._trees(node, "quantity")
        if qs:
            return ast.DirectionStmt(self.span(node), None, self.quantity(qs[0]), kw)
        return ast.DirectionStmt(self.span(node), str(toks[1]), None, kw)

    def _scalar(self, node: Tree) -> ast.ScalarStmt:
        kw = self.kw(self._tokens(node)[0])
        return ast.ScalarStmt(self.span(node), kw, self.quantity(self._trees(node, "quantity")[0]))

    tows_stmt = spacing_stmt = offset_stmt = period_stmt = phase_stmt = shift_stmt = _scalar

    def phases_stmt(self, node: Tree) -> ast.PhasesStmt:
        kw = self.kw(self._tokens(node)[0])
        values = [self.quantity(q) for q in self._trees(self._trees(node, "number_list")[0], "quantity")]
        units = self._trees(node, "unit")
        return ast.PhasesStmt(self.span(node), kw, values, self.name(units[0]) if units else None)

    def section_stmt(self, node: Tree) -> ast.SectionStmt:
        kw = self.kw(self._tokens(node)[0])
        items = []
        for it in self._trees(node, "section_item"):
            items.append(
                ast.SectionItem(
                    self.span(it),
                    self.kw(self._first_token(it)),
                    self.quantity(self._trees(it, "quantity")[0]),
                )
            )
        return ast.SectionStmt(self.span(node), kw, items)

    def _profile_values(self, node: Tree) -> tuple[list[ast.Point] | None, ast.Quantity | None]:
        """The point list or the constant that is a direct child of ``node``."""
        pl = self._trees(node, "point_list")
        if pl:
            points = []
            for pt in self._trees(pl[0], "point"):
                s, v = (self.quantity(q) for q in self._trees(pt, "quantity"))
                points.append(ast.Point(self.span(pt), s, v))
            return points, None
        return None, self.quantity(self._trees(node, "quantity")[-1])

    def profile_stmt(self, node: Tree) -> ast.ProfileStmt:
        kw = self.kw(self._tokens(node)[0])
        var = self.name(self._trees(node, "name")[0])
        period = None
        pp = self._trees(node, "profile_period")
        if pp:
            period = self.quantity(self._trees(pp[0], "tight_quantity")[0])
        points, constant = self._profile_values(node)
        given = None
        pi = self._trees(node, "profile_input")
        if pi:
            ipoints, iconstant = self._profile_values(pi[0])
            given = ast.ProfileInput(self.span(pi[0]), self.kw(self._first_token(pi[0])), ipoints, iconstant)
        return ast.ProfileStmt(self.span(node), kw, var, period, points, constant, given)

    def stochastic_stmt(self, node: Tree) -> ast.StochasticStmt:
        kw = self.kw(self._tokens(node)[0])
        var = self.name(self._trees(node, "name")[0])
        items = []
        for it in self._trees(node, "stochastic_item"):
            si = self._trees(it, "stochastic_input")
            given = self.quantity(self._trees(si[0], "quantity")[0]) if si else None
            items.append(
                ast.StochasticItem(
                    self.span(it),
                    self.kw(self._first_token(it)),
                    self.quantity(self._trees(it, "quantity")[0]),
                    given,
                    self.kw(self._first_token(si[0])) if si else None,
                )
            )
        return ast.StochasticStmt(self.span(node), kw, var, items)

    def path_stmt(self, node: Tree) -> ast.PathStmt:
        kw = self.kw(self._tokens(node)[0])
        shape = self.name(self._trees(node, "name")[0])
        out = ast.PathStmt(self.span(node), kw, shape)
        for it in self._trees(node, "path_item"):
            out.items.append(self.kw(self._first_token(it)))
            out.clearance = out.clearance or self.quantity(self._trees(it, "quantity")[0])
        return out

    def layers_stmt(self, node: Tree) -> ast.LayersStmt:
        kw = self.kw(self._tokens(node)[0])
        out = ast.LayersStmt(self.span(node), kw, [self.name(n) for n in self._trees(node, "name")])
        for it in self._trees(node, "layers_item"):
            out.items.append(self.kw(self._first_token(it)))
            out.gap = out.gap or self.quantity(self._trees(it, "quantity")[0])
        return out

    # -- crossings
    def table(self, node: Tree) -> ast.Table:
        rows = []
        for r in self._trees(node, "row"):
            entries = []
            for e in self._trees(r, "entry"):
                toks = self._tokens(e)
                if toks:  # over / under
                    entries.append(ast.Entry(self.span(toks[0]), str(toks[0]), toks[0].type))
                    continue
                q = self.quantity(e)
                if isinstance(q.expr, ast.RefExpr):  # a name: a named value, or a misspelt 'over'
                    entries.append(ast.Entry(q.span, q.text, "NAME"))
                    continue
                text = self.source_of(e) if q.expr is None else q.text  # '4 mm', '-1', 'n-1'
                entries.append(ast.Entry(q.span, text, "NUMBER" if q.expr is None else "EXPR", q))
            rows.append(ast.Row(self.span(r), entries))
        return ast.Table(self.span(node), rows)

    def crossing_table(self, node: Tree) -> ast.CrossingNode:
        a, b = (self.name(n) for n in self._trees(node, "name"))
        return ast.CrossingNode(self.span(node), a, b, table=self.table(self._trees(node, "table")[0]))

    def pattern_number(self, num: Tree) -> ast.Quantity:
        """A number of a named pattern or its 'move': a signed number, a name or '(' expression ')'."""
        toks, trees = self._tokens(num), self._trees(num)
        if trees:
            e = self.expr(trees[0])
            return ast.Quantity(self.span(num), float("nan"), f"({ast.expr_text(e)})", None, expr=e)
        if toks[0].type == "NAME":
            ref = ast.RefExpr(self.span(toks[0]), self.name(toks[0]))
            return ast.Quantity(ref.span, float("nan"), str(toks[0]), None, expr=ref)
        return self.signed(toks)

    def crossing_pattern(self, node: Tree) -> ast.CrossingNode:
        a, b = (self.name(n) for n in self._trees(node, "name"))
        spec = self._trees(node, "pattern_spec")[0]
        pname = self.name(self._trees(spec, "name")[0])
        numbers: list[ast.Quantity] = []
        for pn in self._trees(spec, "pattern_numbers"):
            numbers.extend(self.pattern_number(num) for num in self._trees(pn, "pattern_number"))
        tables = self._trees(spec, "table")
        move = direction = None
        options = []
        for opt in self._trees(spec, "pattern_option"):
            toks = self._tokens(opt)
            options.append(self.kw(toks[0]))
            if toks[0].type == "MOVE":
                move = self.pattern_number(self._trees(opt, "pattern_number")[0])
            else:
                direction = self.kw(toks[0])
        text = self.source_of(spec)
        if text.startswith("pattern"):
            text = text[len("pattern") :].strip()
        return ast.CrossingNode(
            self.span(node),
            a,
            b,
            pattern=ast.PatternSpec(
                self.span(spec),
                pname,
                numbers,
                self.table(tables[0]) if tables else None,
                move,
                direction,
                options,
                text,
            ),
        )

    def crossing_blanket(self, node: Tree) -> ast.CrossingNode:
        a, b = (self.name(n) for n in self._trees(node, "name"))
        rel = [t for t in self._tokens(node) if t.type in ("OVER", "UNDER")][0]
        return ast.CrossingNode(self.span(node), a, b, relation=self.kw(rel))

    # -- materials (issue 11)
    def material_def(self, node: Tree) -> ast.MaterialDef:
        name = self.name(self._trees(node, "name")[0])
        items = [self.material_item(c) for c in self._trees(node, "material_item")]
        return ast.MaterialDef(self.span(node), name, items)

    def material_item(self, node: Tree) -> ast.MaterialItem:
        """``KEY QUANTITY``; a quantity that is a lone name (``fibre t300``) is a reference."""
        key = self.name(self._trees(node, "name")[0])
        q = self.quantity(self._trees(node, "quantity")[0])
        if isinstance(q.expr, ast.RefExpr):
            return ast.MaterialItem(self.span(node), key, ref=q.expr.name)
        return ast.MaterialItem(self.span(node), key, value=q)

    def matrix_stmt(self, node: Tree) -> ast.MatrixStmt:
        return ast.MatrixStmt(self.span(node), self.name(self._trees(node, "name")[0]))

    def genus_material_stmt(self, node: Tree) -> ast.GenusMaterialStmt:
        return ast.GenusMaterialStmt(self.span(node), self.name(self._trees(node, "name")[0]))

    def correlation(self, node: Tree) -> ast.CorrelationNode:
        a, b, var = (self.name(n) for n in self._trees(node, "name"))
        return ast.CorrelationNode(
            self.span(node), a, b, var, self.quantity(self._trees(node, "quantity")[0])
        )


# ---------------------------------------------------------------------------- entry point


def parse_architecture(path_or_text, filename: str | None = None):
    """Parse and validate an architecture into a :class:`~textile_dsl.language.model.Architecture`.

    Parameters
    ----------
    path_or_text : str, os.PathLike or bytes
        A path to a ``.tex`` file, a bare bundled name (``"plain_weave"`` ->
        ``architectures/plain_weave.tex``), or the source text itself (any
        string containing a newline or ``{``).
    filename : str, optional
        Name shown in error messages (default: the path, or ``<string>``).

    Returns
    -------
    Architecture
        Units converted to mm / deg / mm^2; every genus has all five profiles.

    Raises
    ------
    DSLSyntaxError
        The text does not follow the grammar (or is not UTF-8 / empty).
    DSLSemanticError or MultipleDSLErrors
        It parses but is invalid; all semantic errors of the file are reported at once.

    Notes
    -----
    Cost is linear in the file length plus the size of the crossing tables.
    """
    text, name = read_source(path_or_text, filename)
    path = _source_path(path_or_text)
    if path is None:  # source text: parsed and checked every time
        return architecture_from_syntax(parse_syntax(text, name), path=None)
    # a file: its model is unpickled when an earlier process loaded the same text (issue 13)
    return cached_architecture(
        text, name, str(path), lambda: _build_file(text, name, path), _syntax_sources()
    )


def _build_file(text: str, name: str, path: Path) -> tuple[Architecture, bool]:
    """The model of a file, and whether it may be cached: not when it read other files (plies)."""
    from textile_dsl.language.validate import build_architecture

    used: list[Path] = []

    def loader(p: Path, chain: tuple[str, ...]) -> Architecture:
        used.append(p)
        return _load_used(p, chain)

    arch = build_architecture(
        _parse_file(text, name), loader=loader, chain=(str(path),), directory=path.parent
    )
    return arch, not used


def _syntax_sources() -> tuple[Path, ...]:
    """The files whose text shapes a syntax tree: the grammar, the node classes, this builder."""
    return (grammar_path(), Path(ast.__file__), Path(__file__))


def _parse_file(text: str, name: str) -> ast.TextileNode:
    """:func:`parse_syntax` of a file's text, through the per-user cache of syntax trees.

    A file run again (another seed, cell count or output) is not parsed again: its tree is
    unpickled, and lark is not even imported (language/grammar_cache.py, :func:`cached_syntax`).
    Source text given as a string (:func:`~textile_dsl.api.loads`, the language server) is parsed
    every time.
    """
    return cached_syntax(text, name, parse_syntax, _syntax_sources())


def architecture_from_syntax(tree: ast.TextileNode, *, path: Path | None = None):
    """Check a parsed file into its :class:`Architecture`, as :func:`parse_architecture` does.

    ``path`` is where the text lives (it need not exist yet, e.g. an editor's unsaved buffer):
    the files its plies ``use`` resolve beside it, and it starts the chain of used files.
    """
    from textile_dsl.language.validate import build_architecture

    return build_architecture(
        tree,
        loader=_load_used,
        chain=(str(path),) if path is not None else (),
        directory=path.parent if path is not None else None,
    )


def _source_path(path_or_text) -> Path | None:
    """The resolved path of the file :func:`read_source` reads for ``path_or_text`` (None for text)."""
    if isinstance(path_or_text, bytes) or not isinstance(path_or_text, (str, os.PathLike)):
        return None
    if isinstance(path_or_text, str) and (
        "\n" in path_or_text or "{" in path_or_text or not path_or_text.lstrip("\ufeff").strip()
    ):
        return None
    path = Path(path_or_text)
    if path.is_file():
        return path.resolve()
    bundled = bundled_architecture(path.name) if path.parent == Path(".") else None
    return bundled.resolve() if bundled is not None else None


def _load_used(path: Path, chain: tuple[str, ...]):
    """Read, parse and check a file used by ``ply ... use`` (errors name that file)."""
    from textile_dsl.language.validate import build_architecture

    text, name = read_source(path)
    return build_architecture(_parse_file(text, name), loader=_load_used, chain=chain, directory=path.parent)
