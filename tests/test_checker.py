"""Topology checker: the deliberately invalid files fail with precise messages; CLI exit codes."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import textile_dsl
from textile_dsl.cli import main
from textile_dsl.errors import TopologyError
from textile_dsl.geometry import ellipse_height
from textile_dsl.topology.check import CLASH_FRACTION, check_architecture, check_topology
from textile_dsl.topology.compiler import genus_profile

DATA = Path(__file__).parent / "data" / "invalid"

PLAIN = """
textile pw {{
  cell 4.0 mm x 4.0 mm
  thickness 0.3 mm
  genus warp {{ direction x; tows 2 spacing 2.0 mm offset 1.0 mm; period 4.0 mm shift 2.0 mm
               section area 0.12 mm2 aspect 10; profile z [1.0: {a}, 3.0: -{a}] {warp_extra} }}
  genus weft {{ direction y; tows 2 spacing 2.0 mm offset 1.0 mm; period 4.0 mm shift 2.0 mm
               section area 0.12 mm2 aspect 10; profile z [1.0: -{a}, 3.0: {a}] }}
  crossings warp/weft [[over, under], [under, over]]
}}
"""


def _xi(arch, name):
    return genus_profile(arch.genus(name), "xi")


def test_crossing_twice_names_tows_and_every_point():
    arch = textile_dsl.load(DATA / "crosses_twice.tex")
    t = textile_dsl.compile(arch, cells=(1, 1))
    rep = check_topology(t)
    assert not rep.ok
    found = rep.by_rule("one-crossover")
    assert len(found) == 4  # each warp with each weft
    f = next(f for f in found if f.tows == ("warp1", "weft1"))
    assert "warp1 and weft1 cross 7 times" in f.message
    assert len(f.xy) == 7
    # every reported point lies on both wavy centrelines: y = 1 + xi(x) and x = 1 + xi(y)
    xi_w, xi_f = _xi(arch, "warp"), _xi(arch, "weft")
    for x, y in f.xy:
        assert y == pytest.approx(1.0 + xi_w(x), abs=2e-3)
        assert x == pytest.approx(1.0 + xi_f(y), abs=2e-3)
        assert f"({x:.3f}, {y:.3f})" in f.message
    assert any(abs(x - 1) < 1e-3 and abs(y - 1) < 1e-3 for x, y in f.xy)


def test_same_genus_tows_never_cross():
    # neighbouring warps zigzag in opposite senses by +-1.2 mm, 2 mm apart: they cross
    arch = textile_dsl.loads(PLAIN.format(a=0.07, warp_extra="; profile xi [1.0: 1.2, 3.0: -1.2]"))
    rep = check_topology(textile_dsl.compile(arch, cells=(1, 1)))
    f = rep.by_rule("same-genus")
    assert len(f) == 1 and f[0].tows == ("warp1", "warp2") and f[0].severity == "error"
    assert "never cross" in f[0].message and len(f[0].xy) == 2
    for x, y in f[0].xy:  # crossing points: where the two centrelines meet, y = 2 (midway)
        assert y == pytest.approx(2.0, abs=1e-6)
        assert f"({x:.3f}, {y:.3f})" in f[0].message


def test_stacking_cycle_at_triple_point():
    arch = textile_dsl.load(DATA / "braid_cycle.tex")
    t = textile_dsl.compile(arch, cells=(2, 2))
    rep = check_topology(t)
    cycles = rep.by_rule("stacking")
    assert cycles and all(c.severity == "error" for c in cycles)
    names = list(t.tow_names)
    for c in cycles:
        assert len(c.tows) == 3 and {n.rstrip("0123456789") for n in c.tows} == {"axial", "plus", "minus"}
        idx = [names.index(n) for n in c.tows]
        # consecutive tows of the reported chain are ordered "over" by O^(z), closing the cycle
        for a, b in zip(idx, idx[1:] + idx[:1]):
            assert t.Oz[a, b] == 1
        chain = " over ".join(list(c.tows) + [c.tows[0]])
        assert chain in c.message
        # the location is a triple point: on the axial tow's centreline and at a plus/minus crossing
        ((x, y),) = c.xy
        ax = next(i for i in idx if t.genus[i] == t.genus_names.tolist().index("axial"))
        assert abs(y - t.tow_offset[ax]) < 0.2
        crossing_pts = t.crossing_xy[[set(map(int, p)) <= set(idx) for p in t.crossings]]
        assert np.min(np.hypot(*(crossing_pts - [x, y]).T)) < 0.2
        assert re.search(r"near \(\d+\.\d{3}, \d+\.\d{3}\) mm", c.message)
    first = min(cycles, key=lambda c: np.hypot(*c.xy[0]))
    assert set(first.tows) == {"axial1", "minus1", "plus5"}
    assert first.xy[0][0] == pytest.approx(0.866, abs=0.05) and first.xy[0][1] == pytest.approx(1.0, abs=0.05)


def test_z_profiles_contradicting_crossings():
    arch = textile_dsl.load(DATA / "z_contradicts_crossings.tex")
    rep = check_topology(textile_dsl.compile(arch, cells=(1, 1)))
    geo = rep.by_rule("geometry")
    assert len(geo) == 4 and all(g.severity == "error" for g in geo)
    f = next(g for g in geo if set(g.tows) == {"warp1", "weft1"})
    assert "warp1 must be over weft1 at their crossover (1.000, 1.000) mm" in f.message
    assert "z(warp1) = -0.0700" in f.message and "z(weft1) = 0.0700" in f.message
    assert f.xy == [(1.0, 1.0)]


def test_touch_is_a_warning_and_a_deep_clash_an_error():
    t = ellipse_height(0.12, 10.0)  # 0.1236 mm
    # centroids 2a apart; interpenetration t - 2a
    warn = check_topology(
        textile_dsl.compile(textile_dsl.loads(PLAIN.format(a=0.06, warp_extra="")), cells=(1, 1))
    )
    assert warn.ok and len(warn.by_rule("geometry")) == 4
    w = warn.warnings[0]
    assert w.severity == "warning" and f"{t - 0.12:.4f} mm" in w.message
    a = 0.5 * (t - CLASH_FRACTION * t) - 0.005  # overlap a bit more than CLASH_FRACTION * t
    bad = check_topology(
        textile_dsl.compile(textile_dsl.loads(PLAIN.format(a=round(a, 4), warp_extra="")), cells=(1, 1))
    )
    assert not bad.ok and all(e.rule == "geometry" and "interpenetrate" in e.message for e in bad.errors)
    clean = check_topology(
        textile_dsl.compile(textile_dsl.loads(PLAIN.format(a=0.07, warp_extra="")), cells=(1, 1))
    )
    assert clean.ok and not clean.warnings


def test_stacked_parallel_genera_checked_along_overlap():
    arch = textile_dsl.load("angle_interlock")
    above = arch.genus("top_weft").profile("z").mean() + 0.1
    arch.genus("center_weft").profiles["z"] = (
        arch.genus("center_weft").profiles["z"].model_copy(update={"points": [(0.0, above)]})
    )  # above the top weft it must lie under
    rep = check_topology(textile_dsl.compile(arch, cells=(1, 1)), rules=("stacked-geometry",))
    st = [f for f in rep.errors if f.rule == "stacked-geometry"]
    assert {f.tows for f in st} >= {("top_weft1", "center_weft1")}
    f = next(f for f in st if f.tows == ("top_weft1", "center_weft1"))
    assert "top_weft1 must be over center_weft1" in f.message
    assert f.xy[0][0] == pytest.approx(1.5, abs=0.05)  # the column of weft 1 (x = 1.5 mm, plus xi)


def test_array_sanity_on_a_damaged_topology():
    t = textile_dsl.compile(textile_dsl.load("plain_weave"), cells=(1, 1))
    t.Oz = t.Oz.copy()
    t.Oz[0, 2] = 0  # warp1/weft1 now unordered and not antisymmetric
    t.Orho = t.Orho.copy()
    t.Orho[0, 2] = 1
    t.Orho[2, 0] = -1
    rep = check_topology(t, rules=("arrays",))
    msgs = [e.message for e in rep.errors]
    assert any("O^(z): not antisymmetric" in m for m in msgs)
    assert any("O^(rho): nonzero across genera" in m for m in msgs)
    assert any("listed crossing warp1/weft1 at (1.000, 1.000) mm is unordered" in m for m in msgs)
    with pytest.raises(TopologyError) as exc:
        rep.raise_for_errors()
    assert exc.value.exit_code == 1


def test_check_architecture_default_two_by_two():
    rep = check_architecture(textile_dsl.load("plain_weave"))
    assert rep.ok and rep.size == (8.0, 8.0) and rep.n_tows == 8


# ---------------------------------------------------------------------------------------------
# CLI


@pytest.mark.parametrize("name", ["plain_weave", "angle_interlock", "triaxial_braid"])
def test_cli_check_bundled_valid(name, capsys):
    assert main(["check", name]) == 0
    out = capsys.readouterr()
    assert "VALID: 0 error(s)" in out.out and "Traceback" not in out.out + out.err


@pytest.mark.parametrize(
    "fname,needle",
    [
        ("crosses_twice.tex", "warp1 and weft1 cross 7 times"),
        ("braid_cycle.tex", "axial1 over minus1 over plus5 over axial1"),
        ("z_contradicts_crossings.tex", "warp1 must be over weft1 at their crossover (1.000, 1.000)"),
    ],
)
def test_cli_check_invalid_exit_1(fname, needle, capsys):
    assert main(["check", str(DATA / fname)]) == 1
    out = capsys.readouterr()
    assert needle in out.out and "INVALID" in out.out and "Traceback" not in out.out + out.err


def test_cli_check_syntax_error_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.tex"
    p.write_text("textile bad {\n  cell 4 mm x 4 mm\n  genus warp { direction x; tows two }\n}\n")
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "bad.tex:3:" in err and "Traceback" not in err


def test_cli_check_bad_options_exit_2(capsys):
    assert main(["check", "plain_weave", "--cells", "2by1"]) == 2
    assert main(["check", "no_such_architecture"]) == 2
    err = capsys.readouterr().err
    assert "NXxNY" in err and "no such architecture" in err and "Traceback" not in err


def test_cli_check_default_specimen_is_two_by_two_as_its_help_says(capsys):
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    assert "(default 2x2)" in " ".join(capsys.readouterr().out.split())
    assert main(["check", "plain_weave"]) == 0
    assert "8 tows in a 8 x 8 mm specimen" in capsys.readouterr().out  # 2 x 2 cells of 4 mm
    assert main(["check", "plain_weave", "--cells", "1x1"]) == 0
    assert "4 tows in a 4 x 4 mm specimen" in capsys.readouterr().out


def test_cli_check_strict_turns_warnings_into_exit_1(tmp_path, capsys):
    p = tmp_path / "touch.tex"
    p.write_text(PLAIN.format(a=0.06, warp_extra=""))
    assert main(["check", str(p)]) == 0
    assert main(["check", str(p), "--strict"]) == 1
    assert "warning: [geometry]" in capsys.readouterr().out


def test_cli_compile_npz_json_show(tmp_path, capsys):
    out = tmp_path / "topology.npz"
    assert main(["compile", "angle_interlock", "--cells", "2x1", "-o", str(out)]) == 0
    with np.load(out) as z:
        assert z["Oz"].shape == (28, 28)  # 4 warps + 3 x 8 wefts and z["Oz"].dtype == np.int8
        assert list(z["genus_names"]) == ["warp", "top_weft", "center_weft", "bottom_weft"]
    js = tmp_path / "t.json"
    assert main(["compile", "plain_weave", "--size", "6x6", "-o", str(js)]) == 0
    assert js.read_text().startswith("{")
    assert main(["compile", "plain_weave", "--format", "json", "-o", str(tmp_path / "u")]) == 0
    assert (tmp_path / "u").read_text().startswith("{")
    assert main(["compile", "plain_weave", "--format", "json", "-o", str(tmp_path / "v.npz")]) == 2
    assert main(["compile", "plain_weave", "-o", str(tmp_path / "v.txt")]) == 2
    assert not (tmp_path / "v.npz").exists() and not (tmp_path / "v.txt").exists()
    assert main(["compile", "plain_weave", "--size", "6x6", "--show"]) == 0
    text = capsys.readouterr().out
    assert "O^(z) (Eq. 1)" in text and "O^(rho) (Eq. 2)" in text and "≥" in text and "≤" in text
    assert main(["compile", "plain_weave"]) == 2  # nothing to do
    assert "Traceback" not in capsys.readouterr().err


def test_geometry_uses_crossing_shifted_by_constant_xi():
    # a constant xi of +1 mm moves every weft to x = 2, 4: the crossover z is read there
    text = PLAIN.format(a=0.07, warp_extra="").replace(
        "profile z [1.0: -0.07, 3.0: 0.07] }", "profile z [0.0: 0.07, 2.0: -0.07]; profile xi 1.0 }"
    )
    arch = textile_dsl.loads(text)
    rep = check_topology(textile_dsl.compile(arch, cells=(1, 1)))
    geo = rep.by_rule("geometry")
    # the warp's z at x = 2 is 0 (between its knots): its sections clash with every weft
    assert geo and all(
        abs(f.xy[0][0] - round(f.xy[0][0])) < 1e-9 and round(f.xy[0][0]) in (2, 4) for f in geo
    )


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(a=st.floats(-0.1, 0.1).filter(lambda v: abs(v) > 1e-3))
def test_geometry_verdict_matches_closed_form(a):
    """Plain weave with z amplitude a: centroids 2a apart at each crossover (sign: declared order)."""
    text = PLAIN.format(a=0.0, warp_extra="").replace("[1.0: 0.0, 3.0: -0.0]", f"[1.0: {a!r}, 3.0: {-a!r}]")
    text = text.replace("[1.0: -0.0, 3.0: 0.0]", f"[1.0: {-a!r}, 3.0: {a!r}]")
    assert f"[1.0: {a!r}, 3.0: {-a!r}]" in text and f"[1.0: {-a!r}, 3.0: {a!r}]" in text
    rep = check_topology(textile_dsl.compile(textile_dsl.loads(text), cells=(1, 1)), rules=("geometry",))
    h = float(ellipse_height(0.12, 10.0))
    overlap = h - 2 * a
    geo = rep.by_rule("geometry")
    if a <= 0 or overlap > CLASH_FRACTION * h:
        assert len(rep.errors) == 4 and len(geo) == 4
    elif overlap > 1e-6:
        assert rep.ok and len(rep.warnings) == 4
        assert all(w.data["gap"] == pytest.approx(-overlap, abs=1e-9) for w in rep.warnings)
    else:
        assert rep.ok and not rep.warnings


def test_cli_misspelt_bundled_name_gets_a_did_you_mean(capsys):
    assert main(["check", "plain_wave"]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'plain_weave'?" in err and "Traceback" not in err


def test_generate_notes_ordering_cycles(tmp_path, capsys):
    from pathlib import Path

    bad = Path(__file__).parent / "data" / "invalid" / "braid_cycle.tex"
    assert main(["generate", str(bad), "--seed", "1", "--no-check", "-o", str(tmp_path / "s.npz")]) == 0
    assert "formed a cycle" in capsys.readouterr().err
    assert main(["generate", "triaxial_braid", "--seed", "1", "-o", str(tmp_path / "t.npz")]) == 0
    assert "cycle" not in capsys.readouterr().err


@pytest.mark.parametrize("name", ["braid_cycle", "crosses_twice", "z_contradicts_crossings"])
def test_generate_refuses_an_invalid_topology(name, tmp_path, capsys):
    from pathlib import Path

    bad = Path(__file__).parent / "data" / "invalid" / f"{name}.tex"
    out = tmp_path / "s.npz"
    assert main(["generate", str(bad), "--seed", "1", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "the topology is invalid" in err and "--no-check" in err and "Traceback" not in err
    assert not out.exists()


# ---------------------------------------------------------------------------------------------
# rule names: check_topology(rules=...) selects by the names the findings carry


def test_rule_selectors_are_the_reported_names():
    from textile_dsl.topology.check import DEFAULT_RULES, RULES

    assert DEFAULT_RULES == tuple(r for r in RULES if r != "sections")
    cases = {
        "crosses_twice.tex": (1, 1),
        "braid_cycle.tex": (2, 2),
        "z_contradicts_crossings.tex": (1, 1),
    }
    seen = set()
    for fname, cells in cases.items():
        topo = textile_dsl.compile(textile_dsl.load(DATA / fname), cells=cells)
        full = check_topology(topo, rules=RULES)
        for f in full.errors + full.warnings:
            assert f.rule in RULES
            seen.add(f.rule)
        # each rule alone finds exactly the findings it reports in the full run
        for rule in RULES:
            alone = check_topology(topo, rules=(rule,))
            assert {f.rule for f in alone.errors + alone.warnings} <= {rule}
            if rule != "geometry":  # geometry alone uses the nominal crossing points, not the wavy ones
                assert [str(f) for f in alone.errors + alone.warnings] == [str(f) for f in full.by_rule(rule)]
    assert {"one-crossover", "stacking", "geometry"} <= seen


def test_rules_run_in_a_fixed_order_and_a_single_name_is_accepted():
    topo = textile_dsl.compile(textile_dsl.load(DATA / "z_contradicts_crossings.tex"), cells=(1, 1))
    a = check_topology(topo, rules=("geometry", "arrays"))
    b = check_topology(topo, rules=["arrays", "geometry"])
    assert a.format() == b.format()
    assert (
        check_topology(topo, rules="geometry").format() == check_topology(topo, rules=("geometry",)).format()
    )


@pytest.mark.parametrize("bad", [("crossover",), ("arrays", "geometri"), "stack"])
def test_unknown_rule_name_is_an_option_error_listing_the_rules(bad):
    from textile_dsl.errors import OptionError, TextileError
    from textile_dsl.topology.check import RULES

    topo = textile_dsl.compile(textile_dsl.load("plain_weave"), cells=(1, 1))
    with pytest.raises(OptionError) as exc:
        check_topology(topo, rules=bad)
    assert isinstance(exc.value, TextileError)
    msg = str(exc.value)
    assert all(r in msg for r in RULES)
    for name in [bad] if isinstance(bad, str) else bad:
        if name not in RULES:
            assert repr(name) in msg


def test_distinct_rows_group_rows_equal_bit_for_bit():
    """The stacked-geometry rule searches the flank factors once per distinct row (issue 13): a
    function of each row's numbers gives the same bits through the representatives."""
    from textile_dsl._util import distinct_rows

    rng = np.random.default_rng(3)
    rows = rng.uniform(0.05, 1.0, (40, 4))[rng.integers(0, 40, 5000)]
    rows[:4, 0] = [0.0, -0.0, np.nan, np.nan]
    cols = tuple(rows.T.copy())
    rep, inverse = distinct_rows(cols)
    bits = rows.view(np.int64)
    assert len(rep) == len({tuple(r) for r in bits}) <= 44  # one per distinct bit pattern
    assert np.array_equal(bits[rep][inverse], bits)  # every row is its representative's
    assert distinct_rows(cols[:1])[0].size == len({int(b) for b in bits[:, 0]})
    a, b, c, d = cols

    def f(a, b, c, d):
        return np.sqrt(np.clip(1.0 - (a / (b + 1.0)) ** 2, 0.0, 1.0)) * c + np.argmax(
            np.stack([a, b, c, d]), axis=0
        )

    assert np.array_equal(f(*(x[rep] for x in cols))[inverse], f(a, b, c, d), equal_nan=True)
    empty = distinct_rows((np.zeros(0), np.zeros(0)))
    assert empty[0].size == 0 and empty[1].size == 0
