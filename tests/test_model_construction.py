"""The model classes build their pydantic schemas on first need (issue 13).

``language/model.py`` defers pydantic's schema builds; a command whose file's validated model
comes from the per-user cache then builds none.  These tests check that the classes still show
their fields' signatures and that a second ``generate`` of every bundled architecture whose model
is cached builds no schema, while the first one (no cache) validates as before.
"""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys

from pydantic import BaseModel

from textile_dsl._util import bundled_architecture, bundled_names
from textile_dsl.language.model import Genus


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


def test_the_classes_keep_their_signatures():
    params = list(inspect.signature(Genus).parameters)
    assert params == list(Genus.model_fields)


def test_a_cached_model_builds_no_pydantic_schema(tmp_path):
    probe = (
        "import sys; from textile_dsl.cli import main; from textile_dsl.language import model;"
        "main(sys.argv[1:]); print([c.__name__ for c in vars(model).values()"
        " if isinstance(c, type) and issubclass(c, model.BaseModel) and c.__pydantic_complete__])"
    )
    cache = tmp_path / "cache"
    env = dict(os.environ, TEXTILE_DSL_CACHE_DIR=str(cache))
    for name in bundled_names():
        # a laminate reads its plies' files, which are not in the cache key: validated every time
        uses_files = re.search(r"^\s*ply\b", bundled_architecture(name).read_text(encoding="utf-8"), re.M)
        argv = ["generate", name, "--cells", "1x1", "--seed", "1", "-o", str(tmp_path / f"{name}.npz")]
        built = []
        for _ in range(2):  # the first run validates the file (and builds schemas), the second not
            out = subprocess.run(
                [sys.executable, "-c", probe, *argv], capture_output=True, text=True, check=True, env=env
            )
            built.append(out.stdout.split("\n")[-2])
        assert built[0] != "[]", name
        assert (built[1] == "[]") == (not uses_files), (name, built)
    assert any(cache.glob("architecture-*.pickle"))
