"""Calibrated values written into files whose genera share lines (templates, shared blocks).

A genus made with ``like`` takes its template's ``stochastic`` and ``profile`` lines; a shared
block (``genus a, b { ... }``) gives its genera the same lines.  ``calibrate`` finds inputs per
genus, so the file it writes must give each genus its own inputs and leave every other genus as
it was.  The property tested, on synthetic files and on every bundled architecture: the written
file parses to exactly the model :func:`with_inputs` builds (targets, inputs and curves of every
genus), and to the same topology.
"""

import numpy as np
import pytest

from textile_dsl._util import bundled_names
from textile_dsl.api import compile, generate, load, loads
from textile_dsl.errors import OptionError
from textile_dsl.language.parser import parse_architecture, parse_syntax
from textile_dsl.language.source_edit import find_genus
from textile_dsl.stats.calibration import (
    rewrite_inputs,
    rewrite_profile_inputs,
    rewrite_profiles,
    rewrite_stochastic,
    with_inputs,
)

TEMPLATED = """\
textile templated {
  cell 4 mm x 4 mm
  thickness 0.3 mm
  genus warp { direction x; tows 2; offset 1 mm; shift 2 mm; section area 0.12 mm2 aspect 10
               profile z [0.4: 0.065, 1.6: 0.065, 2.4: -0.065, 3.6: -0.065]
               stochastic z sigma 0.01 mm zeta 3 mm
               stochastic xi sigma 0.02 mm zeta 3 mm }
  genus weft like warp { direction y; profile z [0.4: -0.065, 1.6: -0.065, 2.4: 0.065, 3.6: 0.065] }
  crossings warp/weft pattern plain
}
"""

SHARED = """\
textile shared {
  cell 4 mm x 4 mm
  thickness 0.6 mm
  genus a, b { direction x; tows 2; offset 1 mm; shift 2 mm; section area 0.12 mm2 aspect 10
               stochastic z sigma 0.01 mm zeta 3 mm }
  genus c { direction y; tows 2; offset 1 mm; section area 0.12 mm2 aspect 10
            stochastic z sigma 0.01 mm zeta 3 mm }
  layers a > c > b
}
"""


def _same_model(new, expected):
    assert [g.name for g in new.genera] == [g.name for g in expected.genera]
    for g in expected.genera:
        n = new.genus(g.name)
        assert sorted(n.stochastic) == sorted(g.stochastic), g.name
        for v, st in g.stochastic.items():
            got = n.stochastic[v]
            for attr in ("sigma", "zeta", "input_sigma", "input_zeta"):
                a, b = getattr(got, attr), getattr(st, attr)
                assert (a is None) == (b is None), (g.name, v, attr)
                if a is not None:
                    assert a == pytest.approx(b, rel=1e-4, abs=1e-9), (g.name, v, attr)
        for v in g.profiles:
            for curve in ("profile", "target_profile"):
                pa = np.array(getattr(n, curve)(v).points, dtype=float)
                pb = np.array(getattr(g, curve)(v).points, dtype=float)
                assert pa.shape == pb.shape, (g.name, v, curve)
                np.testing.assert_allclose(pa, pb, rtol=1e-4, atol=2e-5, err_msg=f"{g.name} {v} {curve}")


def _inputs_for(arch, keys):
    return {
        (g, v): (arch.genus(g).sigma(v) * 1.3 + 0.001, arch.genus(g).zeta(v) * 0.7 + 0.1) for g, v in keys
    }


def test_template_genus_gets_its_own_line_and_the_template_keeps_its_own():
    arch = loads(TEMPLATED)
    for keys in ([("warp", "z")], [("weft", "z")], [("warp", "z"), ("weft", "xi")]):
        inputs = _inputs_for(arch, keys)
        tex = rewrite_inputs(TEMPLATED, inputs, arch)
        _same_model(loads(tex), with_inputs(arch, inputs))


def test_shared_block_is_split_so_each_genus_carries_its_inputs():
    arch = loads(SHARED)
    inputs = {("a", "z"): (0.02, 2.0), ("b", "z"): (0.03, 2.5)}
    tex = rewrite_inputs(SHARED, inputs, arch)
    assert "genus b like a" in tex and "input 0.03 mm" in tex
    _same_model(loads(tex), with_inputs(arch, inputs))
    # the split alone changes nothing: rewriting a's line with its own values gives a file
    # that compiles to the same topology and generates the same specimen
    plain = rewrite_stochastic(SHARED, {("a", "z"): (0.01, 3.0)})
    assert "genus b like a" in plain
    t0, t1 = compile(loads(SHARED)), compile(loads(plain))
    assert np.array_equal(np.asarray(t0.Oz), np.asarray(t1.Oz))
    assert np.array_equal(np.asarray(t0.Orho), np.asarray(t1.Orho))
    a0, a1 = generate(t0, rng=3).occ.arrays(), generate(t1, rng=3).occ.arrays()
    assert a0.keys() == a1.keys() and all(np.array_equal(a0[k], a1[k]) for k in a0)


def test_profile_given_to_a_template_is_kept_off_its_inheritors():
    arch = loads(TEMPLATED)
    phi = np.array([0.0, 1.0, 2.0, 3.0])
    for key in (("warp", "z"), ("warp", "xi"), ("weft", "z")):
        profiles = {key: (phi, 0.001 * phi)}
        tex = rewrite_profile_inputs(TEMPLATED, profiles, arch)
        _same_model(loads(tex), with_inputs(arch, {}, profiles))
    # the in-place rewrite: warp's new xi curve must not become weft's
    tex = rewrite_profiles(TEMPLATED, {("warp", "xi"): (phi, 0.001 * phi)})
    new = loads(tex)
    assert new.genus("weft").profile("xi").is_constant
    assert not new.genus("warp").profile("xi").is_constant


@pytest.mark.parametrize("name", bundled_names())
def test_inputs_for_some_genera_reach_exactly_those_genera(name):
    arch = load(name)
    text = arch.source_text
    tree = parse_syntax(text)
    keys = [
        (g.name, v)
        for g in arch.genera
        for v in sorted(g.stochastic)
        if find_genus(tree, g.name) is not None and g.stochastic[v].sigma > 0
    ]
    own = [g.name for g in arch.genera if find_genus(tree, g.name) is not None]
    if not own:  # every genus comes from plies of used files: a clear error, nothing written
        g = arch.genera[0]
        with pytest.raises(OptionError, match=f"no genus '{g.name}' in the source"):
            rewrite_profile_inputs(text, {(g.name, "xi"): (np.array([0.0]), np.array([0.0]))}, arch)
        return
    for chosen, curves in ((keys, own), (keys[::2], own[::2]), (keys[1::2], own[1::2])):
        if not chosen and not curves:
            continue
        inputs = _inputs_for(arch, chosen)
        profiles = {}
        for g in curves:
            period = arch.genus(g).period
            phi = np.linspace(0.0, period, 5)[:-1]
            profiles[(g, "xi")] = (phi, 0.002 * np.sin(2 * np.pi * phi / period))
        tex = rewrite_inputs(text, inputs, arch) if inputs else text
        tex = rewrite_profile_inputs(tex, profiles, arch)
        new = parse_architecture(tex, filename=arch.source_file)
        _same_model(new, with_inputs(arch, inputs, profiles))


def test_profile_of_a_shared_block_gets_its_input_in_the_split_file():
    """The edit of a statement of a shared block is made in the split text (its spans move)."""
    text = SHARED.replace(
        "stochastic z sigma 0.01 mm zeta 3 mm }\n  genus c",
        "stochastic z sigma 0.01 mm zeta 3 mm\n               profile xi [1: 0.01, 3: -0.01] }\n  genus c",
    )
    arch = loads(text)
    phi = np.array([0.0, 1.0, 2.0, 3.0])
    profiles = {("a", "xi"): (phi, 0.001 * phi)}
    tex = rewrite_profile_inputs(text, profiles, arch)
    assert "genus b like a" in tex
    new = loads(tex)
    _same_model(new, with_inputs(arch, {}, profiles))
    assert new.genus("b").profile("xi").points != new.genus("a").profile("xi").points
