"""The per-user cache of the built lark parser (issue 13): loads what was built, never a stale or foreign file."""

from __future__ import annotations

import os

import lark
import pytest

from textile_dsl._util import bundled_architecture, bundled_names
from textile_dsl.language import grammar_cache
from textile_dsl.language.grammar_cache import cache_key, cached_lark
from textile_dsl.language.parser import grammar_path

OPTIONS = {"parser": "lalr", "lexer": "basic", "propagate_positions": True, "maybe_placeholders": False}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("TEXTILE_DSL_CACHE_DIR", str(d))
    return d


def _forbid_building(monkeypatch):
    def refuse(self, *a, **k):
        raise AssertionError("the parser was built, not loaded")

    monkeypatch.setattr(lark.Lark, "__init__", refuse)


def test_second_process_loads_the_parser_and_parses_the_same(cache, monkeypatch):
    text = grammar_path().read_text(encoding="utf-8")
    built = cached_lark(text, **OPTIONS)
    files = list(cache.iterdir())
    assert len(files) == 1 and files[0].name.startswith("grammar-")
    assert files[0].stat().st_mode & 0o077 == 0  # private to the user
    _forbid_building(monkeypatch)
    loaded = cached_lark(text, **OPTIONS)
    assert loaded is not built
    assert loaded.options.propagate_positions and loaded.options.parser == "lalr"
    assert {t.name for t in loaded.terminals} == {t.name for t in built.terminals}
    for name in bundled_names():
        src = bundled_architecture(name).read_text(encoding="utf-8")
        a, b = built.parse(src), loaded.parse(src)
        assert a == b
        assert [(t.type, t.line, t.column) for t in a.scan_values(lambda v: isinstance(v, lark.Token))] == [
            (t.type, t.line, t.column) for t in b.scan_values(lambda v: isinstance(v, lark.Token))
        ]


def test_an_edited_grammar_gets_its_own_entry(cache):
    g1, g2 = 'start: A+\nA: "a"\n', 'start: A+\nA: "b"\n'
    assert cache_key(g1, OPTIONS) != cache_key(g2, OPTIONS)
    assert cache_key(g1, OPTIONS) != cache_key(g1, {**OPTIONS, "propagate_positions": False})
    cached_lark(g1, parser="lalr")
    p2 = cached_lark(g2, parser="lalr")
    assert len(list(cache.iterdir())) == 2
    assert p2.parse("bb") is not None
    with pytest.raises(lark.exceptions.UnexpectedInput):
        p2.parse("aa")


def test_a_corrupt_entry_is_rebuilt_and_replaced(cache):
    g = 'start: A+\nA: "a"\n'
    cached_lark(g, parser="lalr")
    (entry,) = cache.iterdir()
    entry.write_bytes(b"not a pickle")
    assert cached_lark(g, parser="lalr").parse("aaa") is not None
    assert entry.read_bytes() != b"not a pickle"
    entry.write_bytes(entry.read_bytes()[:100])  # truncated, as by a crash mid-write
    assert cached_lark(g, parser="lalr").parse("a") is not None


def test_a_directory_others_can_write_is_neither_read_nor_written(cache):
    cache.mkdir(mode=0o700)
    os.chmod(cache, 0o777)  # shared: a planted pickle there must not be loaded
    g = 'start: A+\nA: "a"\n'
    planted = cache / f"grammar-{cache_key(g, {'parser': 'lalr'})[:32]}.lark.pickle"
    planted.write_bytes(b"planted")
    assert cached_lark(g, parser="lalr").parse("a") is not None
    assert planted.read_bytes() == b"planted"
    assert [p.name for p in cache.iterdir()] == [planted.name]


def test_an_unusable_or_disabled_directory_falls_back_silently(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("TEXTILE_DSL_CACHE_DIR", str(blocker / "below"))  # cannot be created
    assert cached_lark('start: A\nA: "a"\n', parser="lalr").parse("a") is not None
    monkeypatch.setenv("TEXTILE_DSL_CACHE_DIR", "")
    assert grammar_cache.cache_dir() is None
    assert cached_lark('start: A\nA: "a"\n', parser="lalr").parse("a") is not None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_the_default_directory_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("TEXTILE_DSL_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert grammar_cache.cache_dir() == tmp_path / "textile-dsl"


# ---------------------------------------------------------------------------- syntax trees of files


def test_every_bundled_file_loads_its_cached_tree_equal_to_a_fresh_parse(cache, monkeypatch):
    from textile_dsl.language import parser

    for name in bundled_names():
        path = bundled_architecture(name)
        first = parser.parse_architecture(path)  # parses, stores the tree
        fresh = parser.parse_syntax(path.read_text(encoding="utf-8"), str(path))
        calls = []
        real = parser.parse_syntax
        monkeypatch.setattr(
            parser, "parse_syntax", lambda *a, calls=calls, real=real: calls.append(a) or real(*a)
        )
        cached = parser._parse_file(path.read_text(encoding="utf-8"), str(path))
        again = parser.parse_architecture(path)
        monkeypatch.setattr(parser, "parse_syntax", real)
        assert calls == [], name  # both came from the cache
        assert repr(cached) == repr(fresh), name  # every node, span and number as parsed (NaN != NaN)
        assert again.model_dump() == first.model_dump(), name
        assert again.source_text == first.source_text and again.source_file == first.source_file
    entries = sorted(p.name for p in cache.iterdir() if p.name.startswith("syntax-"))
    assert len(entries) == len(bundled_names())
    assert all((cache / e).stat().st_mode & 0o077 == 0 for e in entries)


def test_an_edited_file_is_parsed_again_and_a_syntax_error_is_never_stored(cache, tmp_path):
    from textile_dsl.errors import DSLSyntaxError
    from textile_dsl.language.parser import parse_architecture

    f = tmp_path / "t.tex"
    src = bundled_architecture("plain_weave").read_text(encoding="utf-8")
    f.write_text(src, encoding="utf-8")
    a = parse_architecture(f)
    f.write_text(src.replace("textile plain_weave", "textile plain_weave_2", 1), encoding="utf-8")
    assert parse_architecture(f).name == "plain_weave_2" and a.name == "plain_weave"
    assert len([p for p in cache.iterdir() if p.name.startswith("syntax-")]) == 2
    f.write_text(src.replace("{", "{ ;;", 1) + "\n}", encoding="utf-8")
    for _ in range(2):  # raised afresh each time, with its position
        with pytest.raises(DSLSyntaxError) as exc:
            parse_architecture(f)
        assert str(f) in exc.value.format()
    assert len([p for p in cache.iterdir() if p.name.startswith("syntax-")]) == 2


def test_text_given_as_a_string_is_not_stored(cache):
    from textile_dsl.language.parser import parse_architecture

    parse_architecture(bundled_architecture("plain_weave").read_text(encoding="utf-8"))
    assert not list(cache.glob("syntax-*"))


def test_a_foreign_corrupt_or_mismatched_tree_is_not_used(cache, monkeypatch):
    from textile_dsl.language import parser

    path = bundled_architecture("plain_weave")
    text = path.read_text(encoding="utf-8")
    good = parser.parse_architecture(path).model_dump()
    (entry,) = [p for p in cache.iterdir() if p.name.startswith("syntax-")]
    entry.write_bytes(b"not a pickle")
    assert parser.parse_architecture(path).model_dump() == good
    import pickle

    other = parser.parse_syntax(bundled_architecture("angle_interlock").read_text(encoding="utf-8"))
    entry.write_bytes(pickle.dumps(("0" * 64, other)))  # another key under this name
    assert parser._parse_file(text, str(path)).name.text == "plain_weave"
    os.chmod(cache, 0o777)  # a directory others can write: not read
    entry.write_bytes(
        pickle.dumps((grammar_cache.syntax_key(text, str(path), parser._syntax_sources()), other))
    )
    assert parser._parse_file(text, str(path)).name.text == "plain_weave"


def test_the_oldest_trees_beyond_the_limit_are_removed(cache, monkeypatch, tmp_path):
    from textile_dsl.language.parser import parse_architecture

    monkeypatch.setattr(grammar_cache, "MAX_SYNTAX_ENTRIES", 2)
    src = bundled_architecture("plain_weave").read_text(encoding="utf-8")
    for i in range(4):
        f = tmp_path / f"t{i}.tex"
        f.write_text(src, encoding="utf-8")
        parse_architecture(f)
        os.utime(next(iter(sorted(cache.glob("syntax-*"), key=os.path.getmtime))), ns=(i, i))
    assert len(list(cache.glob("syntax-*.pickle"))) == 2


def _two_processes(code: str, cache) -> list[str]:
    """The standard output of ``python -c code`` run twice in fresh processes sharing ``cache``."""
    import subprocess
    import sys

    env = {**os.environ, "TEXTILE_DSL_CACHE_DIR": str(cache)}
    return [
        subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        ).stdout
        for _ in range(2)
    ]


def test_a_second_process_does_not_import_lark(cache):

    code = "import sys, textile_dsl; textile_dsl.load('angle_interlock'); print('lark' in sys.modules)"
    out = _two_processes(code, cache)
    assert out == ["True\n", "False\n"]


# ---------------------------------------------------------------------------- validated models of files


def _refuse_checking(monkeypatch):
    from textile_dsl.language import validate

    def refuse(*a, **k):
        raise AssertionError("the file was checked again, not loaded")

    monkeypatch.setattr(validate, "build_architecture", refuse)


def test_every_bundled_file_loads_its_cached_model_equal_to_a_fresh_check(cache, monkeypatch):
    from tests.test_model_construction import _shape
    from textile_dsl.language import parser

    for name in bundled_names():
        path = bundled_architecture(name)
        first = parser.parse_architecture(path)
        stored = any(cache.glob("architecture-*.pickle"))
        with monkeypatch.context() as m:
            if stored:
                _refuse_checking(m)
            again = parser.parse_architecture(path)
        assert _shape(again) == _shape(first) and repr(again) == repr(first), name
        assert again is not first and again.genera[0] is not first.genera[0]
        assert again.model_dump() == first.model_dump() and repr(again.materials) == repr(first.materials)
        for p in cache.glob("architecture-*.pickle"):
            p.unlink()
    assert not (cache / "architecture").exists()


def test_a_file_that_uses_other_files_is_checked_every_time(cache, tmp_path):
    from textile_dsl.language.parser import parse_architecture

    f = tmp_path / "laminate.tex"
    f.write_text(
        'textile lam {\n  ply a use plain_weave\n  ply b use "weave.tex" shift 1 mm, 1 mm\n}\n',
        encoding="utf-8",
    )
    (tmp_path / "weave.tex").write_text(bundled_architecture("plain_weave").read_text(encoding="utf-8"))
    a = parse_architecture(f)
    assert not list(cache.glob("architecture-*"))  # the used files are not in the key: never stored
    src = bundled_architecture("plain_weave").read_text(encoding="utf-8")
    (tmp_path / "weave.tex").write_text(src.replace("area 0.12 mm2", "area 0.11 mm2", 1), encoding="utf-8")
    b = parse_architecture(f)
    assert a.model_dump() != b.model_dump()  # the edited ply is seen


def test_an_edited_or_moved_file_is_checked_again_and_an_error_is_never_stored(cache, tmp_path, monkeypatch):
    from textile_dsl.errors import DSLSemanticError
    from textile_dsl.language.parser import parse_architecture

    src = bundled_architecture("plain_weave").read_text(encoding="utf-8")
    f = tmp_path / "t.tex"
    f.write_text(src, encoding="utf-8")
    assert parse_architecture(f).name == "plain_weave"
    f.write_text(src.replace("textile plain_weave", "textile plain_weave_2", 1), encoding="utf-8")
    assert parse_architecture(f).name == "plain_weave_2"
    g = tmp_path / "u.tex"
    g.write_text(src, encoding="utf-8")
    assert parse_architecture(g).source_file == str(g)  # another path: its own entry, its own spans
    assert len(list(cache.glob("architecture-*.pickle"))) == 3
    f.write_text(src.replace("tows 2;", "tows 0;", 1), encoding="utf-8")
    for _ in range(2):  # raised afresh each time, with its position
        with pytest.raises(DSLSemanticError) as exc:
            parse_architecture(f)
        assert str(f) in exc.value.format()
    assert len(list(cache.glob("architecture-*.pickle"))) == 3


def test_a_foreign_corrupt_or_mismatched_model_is_not_used(cache):
    import pickle

    from textile_dsl.language import parser

    path = bundled_architecture("plain_weave")
    good = parser.parse_architecture(path).model_dump()
    (entry,) = cache.glob("architecture-*.pickle")
    entry.write_bytes(b"not a pickle")
    assert parser.parse_architecture(path).model_dump() == good
    other = parser.parse_architecture(bundled_architecture("twill_2_2"))
    entry.write_bytes(pickle.dumps(("0" * 64, other)))  # another key under this name
    assert parser.parse_architecture(path).model_dump() == good


def test_the_key_holds_the_language_modules_and_a_second_process_imports_no_validation(cache):

    from textile_dsl.language import parser

    path = bundled_architecture("plain_weave")
    text = path.read_text(encoding="utf-8")
    key = grammar_cache.architecture_key(text, str(path), str(path), parser._syntax_sources())
    assert key is not None and key != grammar_cache.syntax_key(text, str(path), parser._syntax_sources())
    code = (
        "import sys, textile_dsl; textile_dsl.load('angle_interlock');"
        "print('textile_dsl.language.validate' in sys.modules, 'lark' in sys.modules)"
    )
    out = _two_processes(code, cache)
    assert out == ["True True\n", "False False\n"]
