"""The seed-independent part of the trial tows is computed once per topology and grid (issue 13):
specimens do not depend on what was generated before them, nor on changes made to the sections
a previous call returned."""

from __future__ import annotations

import numpy as np
import pytest

from textile_dsl._util import bundled_names
from textile_dsl.api import load
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.trial import trial_sections
from textile_dsl.topology.compiler import compile_topology

FIELDS = ("tow", "row", "axis", "s", "centre", "nperp", "values", "deviation")


def _sections(topo, grid, seed, **kw):
    sec, info = trial_sections(topo, grid, np.random.SeedSequence(seed), **kw)
    return {f: getattr(sec, f).copy() for f in FIELDS}, info, sec


@pytest.mark.parametrize("name", bundled_names())
def test_trial_sections_do_not_depend_on_earlier_calls(name):
    topo = compile_topology(load(name))
    other = compile_topology(load("plain_weave" if name != "plain_weave" else "twill_2_2"))
    g = make_grid(topo.size)
    first, info1, sec = _sections(topo, g, 11)
    for f in FIELDS:  # a caller scribbling over its sections does not reach the next specimen
        getattr(sec, f)[...] = 0
    again, info2, _ = _sections(topo, g, 11)
    _sections(other, make_grid(other.size), 11)  # another topology in between
    _sections(topo, make_grid(topo.size, grid=(37, 23)), 11)  # and another grid
    third, info3, _ = _sections(topo, g, 11)
    fresh, _, _ = _sections(compile_topology(load(name)), g, 11)  # an equal topology, another object
    for f in FIELDS:
        for got in (again, third, fresh):
            np.testing.assert_array_equal(got[f], first[f], err_msg=f)
    assert info1 == info2 == info3
    if np.any(first["deviation"]):  # a stochastic architecture: the seed still matters
        other_seed, _, _ = _sections(topo, g, 12)
        assert not np.array_equal(other_seed["deviation"], first["deviation"])
