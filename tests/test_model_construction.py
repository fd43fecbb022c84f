"""The model classes' direct construction (issue 13): the same objects and errors as pydantic's.

``language/model.py`` sets the values of a call whose values are exactly of their fields' types
without running pydantic's validator (whose schemas are then never built by a command that loads a
file and generates from it); everything else is validated by pydantic.  These tests compare the two
on every bundled architecture and on the files of ``tests/data``, and on calls that must convert
or fail.
"""

from __future__ import annotations

import inspect
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel, ValidationError

from textile_dsl._util import bundled_names
from textile_dsl.errors import SourceSpan, TextileError
from textile_dsl.language import model
from textile_dsl.language.model import Architecture, CrossingRule, Genus, Profile, Stochastic
from textile_dsl.language.parser import parse_architecture

ROOT = Path(__file__).resolve().parent.parent
DATA_FILES = sorted((ROOT / "tests" / "data").rglob("*.tex"))


def _shape(o):
    """Everything of a model tree that validation decides: classes, fields set, values and their types."""
    if isinstance(o, BaseModel):
        return (
            type(o).__name__,
            tuple(sorted(o.model_fields_set)),
            o.__pydantic_extra__,
            o.__pydantic_private__,
            tuple((k, _shape(v)) for k, v in o.__dict__.items()),
        )
    if isinstance(o, (list, tuple)):
        return (type(o).__name__, tuple(_shape(x) for x in o))
    if isinstance(o, dict):
        return ("dict", tuple((k, _shape(v)) for k, v in o.items()))
    if isinstance(o, float):
        return ("float", o.hex())
    return (type(o).__name__, repr(o))


def _load(source, validated: bool, monkeypatch):
    with monkeypatch.context() as m:
        m.setenv("TEXTILE_DSL_CACHE_DIR", "")  # built every time: no model from the per-user cache
        if validated:  # every call goes through pydantic's validator, as before issue 13
            m.setattr(model, "_exact_values", lambda cls, data: None)
        try:
            arch = parse_architecture(source)
        except TextileError as exc:
            return "error", exc.format()
    return _shape(arch), repr(arch), arch.model_dump()


@pytest.mark.parametrize("source", bundled_names() + [str(p) for p in DATA_FILES])
def test_loading_gives_what_pydantic_validation_gives(source, monkeypatch):
    try:
        text = Path(source).read_text(encoding="utf-8") if source.endswith(".tex") else None
    except UnicodeDecodeError:  # the file of the error catalogue that is not UTF-8
        text = None
    fast = _load(source, False, monkeypatch)
    assert fast == _load(source, True, monkeypatch)
    if text is not None:  # the same from source text (no syntax-tree cache)
        assert _load(text, False, monkeypatch) == _load(text, True, monkeypatch)


def test_exact_values_are_copied_and_others_are_converted_or_refused():
    span = SourceSpan("f.tex", 1, 2)
    points = [(0.0, 1.0), (0.5, -1.0)]
    p = Profile(variable="z", period=1.0, points=points, span=span)
    assert p.points == points and p.points is not points and p.span is span
    g = Genus(name="g", direction=0.0, tows=2, spacing=1.0, period=4.0, profiles={"z": p}, phases=[0.0])
    assert (
        g.profiles["z"] is p
        and g.stochastic == {}
        and g.model_fields_set
        == {
            "name",
            "direction",
            "tows",
            "spacing",
            "period",
            "profiles",
            "phases",
        }
    )
    table = [[1, -1]]
    r = CrossingRule(a="a", b="b", table=table)
    table[0][0] = -1
    assert r.table == [[1, -1]]  # a fresh inner list, as pydantic's
    # values not exactly of the field's type: pydantic converts them
    q = Profile(variable="z", period=1, points=[[0, 1]])
    assert type(q.period) is float and q.points == [(0.0, 1.0)] and type(q.points[0]) is tuple
    a = Architecture(name="t", cell=[1, 2], thickness=1, genera=[g])
    assert a.cell == (1.0, 2.0) and type(a.thickness) is float
    # and refuses what it refuses, with its messages (model_validate runs only pydantic's validator)
    for cls, kw in (
        (Profile, {"variable": "q", "period": 1.0, "points": []}),
        (Profile, {"variable": "z", "period": 1.0}),
        (Stochastic, {"variable": "z", "sigma": 0.1, "colour": "red"}),
        (Genus, {"name": "g", "direction": "x", "tows": 2, "spacing": 1.0, "period": 4.0, "profiles": {}}),
    ):
        with pytest.raises(ValidationError) as exc:
            cls(**kw)
        with pytest.raises(ValidationError) as ref:
            cls.model_validate(kw)
        assert str(exc.value) == str(ref.value)


def test_the_classes_keep_their_signatures():
    params = list(inspect.signature(Genus).parameters)
    assert params == list(Genus.model_fields)


def test_generate_builds_no_pydantic_schema(tmp_path):
    probe = (
        "import sys; from textile_dsl.cli import main; from textile_dsl.language import model;"
        "main(sys.argv[1:]); print([c.__name__ for c in vars(model).values()"
        " if isinstance(c, type) and issubclass(c, model.BaseModel) and c.__pydantic_complete__])"
    )
    for name in bundled_names():
        argv = ["generate", name, "--cells", "1x1", "--seed", "1", "-o", str(tmp_path / f"{name}.npz")]
        out = subprocess.run([sys.executable, "-c", probe, *argv], capture_output=True, text=True, check=True)
        assert out.stdout.split("\n")[-2] == "[]", name
