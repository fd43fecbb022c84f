"""Derived geometry (issue 10): layer stacks, derived z paths, normal sections, ``explain``."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

import textile_dsl
from textile_dsl._util import bundled_names, resource_dir
from textile_dsl.errors import TextileError
from textile_dsl.geometry import ellipse_height
from textile_dsl.language.emit import core_text
from textile_dsl.language.parser import parse_architecture
from textile_dsl.topology.check import (
    DEFAULT_RULES,
    MAX_INCLINATION_DEG,
    check_architecture,
    check_topology,
)

DATA = Path(__file__).parent / "data" / "derived"
#: the bundled files written with derived geometry (no z written): they must say so
DERIVED_BUNDLED = (
    "twill_2_2",
    "satin_5",
    "orthogonal_3d",
    "layer_to_layer",
    "biaxial_braid",
    "ncf_biaxial",
    "hybrid_plain",
    "laminate_plain_2ply",
)

WEAVE = """textile t {{
  cell {L} mm x {L} mm
  genus warp {{ direction x; tows {n}; section area 0.12 mm2 aspect 10; path {shape} }}
  genus weft {{ direction y; tows {n}; section area 0.12 mm2 aspect 10; path {shape} }}
  crossings warp/weft pattern {pattern}
}}
"""

PATTERNS = [
    ("plain", 2),
    ("twill 2/2 right", 4),
    ("twill 3/1 right", 4),
    ("twill 2/1 left", 3),
    ("satin 4", 4),
    ("satin 5 move 2", 5),
    ("satin 5 move 3", 5),
    ("satin 8 move 3", 8),
    ("basket 2", 4),
]


def _weave(pattern: str, n: int, shape: str = "plateau") -> str:
    return WEAVE.format(L=2 * n, n=n, shape=shape, pattern=pattern)


def _report(arch, cells=(2, 2), **kw):
    return check_architecture(arch, cells=cells, **kw)


# ---------------------------------------------------------------------------- derived z paths


@pytest.mark.parametrize("shape", ["plateau", "smooth"])
@pytest.mark.parametrize(("pattern", "n"), PATTERNS, ids=[p for p, _ in PATTERNS])
def test_derived_paths_give_zero_geometry_warnings(pattern, n, shape):
    arch = parse_architecture(_weave(pattern, n, shape))
    rep = _report(arch)
    assert rep.ok and not rep.warnings, rep.format()
    assert rep.checked["crossovers"] > 0
    # and the z path agrees with the table at every crossing: over means higher
    t = textile_dsl.compile(arch, cells=(1, 1))
    for (m, k), xy in zip(t.crossings, t.crossing_xy):
        zs = []
        for tow in (m, k):
            g = t.genus_of(tow)
            zs.append(float(g.profile("z")(np.asarray(xy) @ t.tow_direction[tow] - t.tow_phase[tow])))
        assert np.sign(zs[0] - zs[1]) == t.Oz[m, k]


@pytest.mark.parametrize("name", bundled_names())
def test_every_bundled_file_checks_clean(name):
    rep = _report(textile_dsl.load(name))
    assert rep.ok and not rep.warnings, rep.format()


@pytest.mark.parametrize("name", DERIVED_BUNDLED)
def test_new_bundled_files_write_no_z_and_fit_the_budget(name):
    path = Path(textile_dsl.__file__).resolve().parent.parent / "architectures" / f"{name}.tex"
    text = path.read_text()
    code = [ln for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    assert len(code) <= (15 if name == "orthogonal_3d" else 12), len(code)
    assert all(len(ln) <= 100 for ln in text.splitlines())
    assert "profile z" not in text and "thickness" not in "\n".join(code)
    assert text.startswith("#") and "ours" in text.split("textile ")[0]  # header states the source


@pytest.mark.parametrize("name", DERIVED_BUNDLED)
def test_new_bundled_files_generate_without_interpenetration(name):
    from textile_dsl.generator import generate
    from textile_dsl.generator.verify import check_occupancy

    topo = textile_dsl.compile(textile_dsl.load(name), cells=(1, 1))
    for seed in (1, 2):
        sp = generate(topo, rng=seed)
        o = sp.occ
        c = check_occupancy(
            o.tow, o.i, o.j, o.zlo, o.zhi, np.asarray(topo.Oz), np.asarray(topo.genus), len(sp.y)
        )
        assert c.cohabited_pairs > 0
        assert c.overlaps == 0 and c.order_errors == 0, (name, seed, c)


def test_derived_plain_weave_has_the_bundled_topology():
    derived = textile_dsl.load(str(DATA / "plain_weave_derived.tex"))
    bundled = textile_dsl.load("plain_weave")
    for cells in [(1, 1), (2, 3)]:
        a, b = textile_dsl.compile(derived, cells=cells), textile_dsl.compile(bundled, cells=cells)
        for field in (
            "Oz",
            "Orho",
            "crossings",
            "crossing_xy",
            "tow_offset",
            "tow_phase",
            "genus",
            "tow_names",
        ):
            assert np.array_equal(np.asarray(getattr(a, field)), np.asarray(getattr(b, field))), field
    # the derived plateaus are those the bundled file writes by hand, to 0.02 mm and 0.0002 mm
    for g, h in zip(derived.genera, bundled.genera):
        s = np.linspace(0, 4, 81)
        assert np.max(np.abs(g.profile("z")(s) - h.profile("z")(s))) < 0.01
        assert g.profile("z")(1.0) == pytest.approx(h.profile("z")(1.0), abs=2e-4)


def test_phases_are_chosen_and_respected():
    arch = parse_architecture(_weave("satin 5 move 2", 5))
    warp = arch.genus("warp")
    assert warp.phases is None and warp.shift != 0  # a regular satin: a constant shift
    arch4 = parse_architecture(_weave("satin 4", 4))
    assert arch4.genus("warp").phases is not None  # the irregular 4-end satin: explicit phases
    # phases written in the file must fit: a twill with the wrong shift is refused, positioned
    bad = _weave("twill 2/2 right", 4).replace("direction x;", "direction x; shift 4 mm;")
    with pytest.raises(TextileError, match="do not follow one z path with the phases the file gives"):
        parse_architecture(bad)


def test_bias_derivation_braid():
    arch = textile_dsl.load("biaxial_braid")
    plus = arch.genus("plus")
    z = plus.profile("z")
    s = np.linspace(0, plus.period, 400)
    assert z(s).max() > 0 > z(s).min()  # it interlaces: over and under along the bias tow
    rep = _report(arch, rules=("geometry", "one-crossover"))
    assert rep.checked["crossovers"] > 50 and not rep.errors and not rep.warnings


BIAS = """textile b {{ cell bias {a} deg spacing {S} mm tows 2
  genus plus {{ direction {a} deg; tows 2; spacing {S} mm; period 2*{S} mm/sin({c} deg)
    section area 0.1131 mm2 aspect 10; path plateau clearance 0.005 mm }}
  genus minus like plus {{ direction -{a} deg; offset {o} mm }}
  crossings plus/minus pattern plain }}"""


def _plateau_and_ramp(z, period: float) -> tuple[float, float]:
    """Half-length of the upper plateau and length of one ramp of a two-level path (mm)."""
    s = np.linspace(0.0, period, 200_001)[:-1]
    v = z(s)
    top, low = v.max(), v.min()
    up = np.mean(np.abs(v - top) < 1e-12) * period
    down = np.mean(np.abs(v - low) < 1e-12) * period
    return 0.5 * up, 0.5 * (period - up - down)


@pytest.mark.parametrize(
    ("S", "regime"), [(2.2, "footprint"), (1.9, "steepest ramp"), (1.4, "overlapping footprints")]
)
def test_bias_plateaus_cover_the_sheared_footprint(S, regime):
    """At a 60 deg crossing the footprint of the crossing tow along a tow is w/(2 sin) + (w/2) cot
    (the shear across the own width); the plateau covers all of it where a ramp fits between two
    footprints, leaves a 45 deg ramp where only a steeper one would fit, and stays capped at 0.35
    of the interval where the footprints overlap."""
    from textile_dsl.language.zpath import BIAS_RAMP_MAX_DEG, PLATEAU_CAP

    theta = np.radians(60.0)
    arch = parse_architecture(BIAS.format(a=30, c=60, S=S, o=S / 2))
    plus = arch.genus("plus")
    half, ramp = _plateau_and_ramp(plus.profile("z"), plus.period)
    w, gap = 1.2, S / np.sin(theta)  # the tows' width (0.1131 mm2, aspect 10) and the interval
    footprint = w / (2 * np.sin(theta)) + (w / 2) / np.tan(theta)
    dz = 2 * max(v for _, v in plus.profile("z").points)
    rep = check_topology(textile_dsl.compile(arch, cells=(2, 2)), rules=("sections",), grid_spacing=0.03)
    if regime == "footprint":
        assert 2 * footprint + dz < gap  # a 45 deg ramp fits between the footprints
        assert half == pytest.approx(footprint, abs=1e-3)
        assert not rep.warnings, rep.format()
    elif regime == "steepest ramp":
        assert 2 * footprint < gap < 2 * footprint + dz
        assert ramp == pytest.approx(dz / np.tan(np.radians(BIAS_RAMP_MAX_DEG)), abs=1e-3)
        assert PLATEAU_CAP * gap < half < footprint
        assert not rep.warnings, rep.format()
    else:
        assert 2 * footprint > gap
        assert half == pytest.approx(PLATEAU_CAP * gap, abs=1e-3)  # as before bias plateaus grew
        assert rep.warnings  # no ramp can pass between overlapping footprints


def test_right_angle_plateaus_stay_capped():
    """Right-angle crossings have no shear: the reference plain weave's plateaus stay capped at 0.35
    of the 1 mm interval although its tows are 0.875 mm wide (what its yarn fraction is pinned to)."""
    from textile_dsl.language.zpath import PLATEAU_CAP

    arch = textile_dsl.load(resource_dir("architectures") / "reference" / "scida_plain_weave.tex")
    warp = arch.genus("warp")
    half, _ = _plateau_and_ramp(warp.profile("z"), warp.period)
    assert half == pytest.approx(PLATEAU_CAP * 1.0, abs=1e-3)
    assert 0.5 * 0.6875 / (np.pi / 4) > PLATEAU_CAP  # the half width would take more


def test_smooth_path_is_smooth_and_level_at_crossings():
    arch = parse_architecture(_weave("plain", 2, "smooth"))
    z = arch.genus("warp").profile("z")
    assert len(z.points) > 8  # tabulated cosine ramps
    d = np.diff(z(np.array([-1e-3, 0.0, 1e-3])))  # warp 0 crosses weft 0 at s = 0
    assert np.all(np.abs(d) < 1e-4)


# ---------------------------------------------------------------------------- layer stacks

STACK = """textile s {{
  cell 4 mm x 4 mm
  {thickness}
  genus a {{ direction y; tows 2; section area 0.2 mm2 aspect 8 }}
  genus b {{ direction x; tows 2; section area 0.2 mm2 aspect 8 }}
  genus c {{ direction y; tows 2; section area 0.2 mm2 aspect 8 }}
  layers a > b > c {gap}
  {extra}
}}
"""


def test_layer_levels_rules_and_thickness():
    arch = parse_architecture(STACK.format(thickness="", gap="gap 0.05 mm", extra=""))
    h = float(ellipse_height(0.2, 8))
    z = {g.name: g.profile("z").points[0][1] for g in arch.genera}
    assert z["a"] - z["b"] == pytest.approx(h + 0.05) and z["b"] - z["c"] == pytest.approx(h + 0.05)
    assert z["b"] == pytest.approx(0.0)
    assert arch.thickness == pytest.approx(3 * h + 0.1)
    rel = {(r.a, r.b): r.table for r in arch.crossings}
    assert rel == {("a", "b"): [[1]], ("a", "c"): [[1]], ("b", "c"): [[1]]}
    rep = _report(arch)
    assert rep.ok and not rep.warnings, rep.format()


def test_layer_stack_with_a_stated_thickness():
    ok = parse_architecture(STACK.format(thickness="thickness 1 mm", gap="", extra=""))
    assert ok.thickness == 1.0
    with pytest.raises(TextileError, match="the layer stack is .* thick, more than the thickness 0.3 mm"):
        parse_architecture(STACK.format(thickness="thickness 0.3 mm", gap="", extra=""))


def test_layer_stack_errors_are_positioned():
    with pytest.raises(TextileError) as info:
        parse_architecture(STACK.format(thickness="", gap="", extra="crossings c over a"))
    msg = info.value.format()
    assert "contradicts the layer stack" in msg and "reorder the layers" in msg
    assert ":8:" in str(info.value)  # at the rule, line 8 of the text
    src = STACK.format(thickness="", gap="", extra="").replace("layers a > b > c", "layers a > b > a")
    with pytest.raises(TextileError, match="listed twice in 'layers'"):
        parse_architecture(src)
    # an agreeing explicit rule is fine
    parse_architecture(STACK.format(thickness="", gap="", extra="crossings a over c"))


def test_gaps_grow_for_binders_passing_between_layers():
    arch = textile_dsl.load("layer_to_layer")
    z = [arch.genus(f"w{i}").profile("z").points[0][1] for i in range(1, 5)]
    h_w = float(ellipse_height(0.2513, 8))
    h_b = float(ellipse_height(0.1414, 8))
    assert np.diff(z) == pytest.approx([-(h_w + h_b)] * 3)  # one binder height between layers


def test_layer_to_layer_binders_link_adjacent_weft_layers():
    """Binder genus b_k weaves between weft layers k and k+1 only: over w_k in one weft column,
    under w_(k+1) in the next; every other layer it passes on one side throughout."""
    arch = textile_dsl.load("layer_to_layer")
    rules = {(r.a, r.b): np.asarray(r.table) for r in arch.crossings}
    binders = [g.name for g in arch.genera if g.name.startswith("b")]
    assert binders == ["b1", "b2", "b3"]
    for k, b in enumerate(binders, start=1):
        for j in range(1, 5):
            table = rules[(b, f"w{j}")]
            if j in (k, k + 1):  # the two layers it links: over in one column, under in the other
                assert set(table.ravel()) == {-1, 1}, (b, j)
            else:  # above the layers over both, below those under both
                assert set(table.ravel()) == {1 if j > k + 1 else -1}, (b, j)
        upper, lower = rules[(b, f"w{k}")], rules[(b, f"w{k + 1}")]
        for tow in range(upper.shape[0]):
            over_col = int(np.flatnonzero(upper[tow] == 1)[0])
            assert lower[tow, over_col] == 1 and upper[tow, 1 - over_col] == -1
            assert lower[tow, 1 - over_col] == -1  # under the lower layer in the next column
        # and its z path passes above w_k's top and below w_(k+1)'s bottom
        z = arch.genus(b).profile("z")
        zu, zl = (arch.genus(f"w{i}").profile("z").points[0][1] for i in (k, k + 1))
        h_w = float(ellipse_height(0.2513, 8))
        h_b = float(ellipse_height(0.1414, 8))
        levels = [v for _, v in z.points]
        assert max(levels) == pytest.approx(zu + (h_w + h_b) / 2)
        assert min(levels) == pytest.approx(zl - (h_w + h_b) / 2)


def test_depth_table_expands_to_layer_tables():
    arch = textile_dsl.load("orthogonal_3d")
    rules = {(r.a, r.b): r.table for r in arch.crossings}
    for w in ("w1", "w2", "w3", "w4"):
        assert rules[("binder", w)] == [[1, -1], [-1, 1]]
    assert rules[("w1", "top_stuffer")] == [[1]] and rules[("top_stuffer", "w4")] == [[1]]


def test_derived_path_that_cannot_clear_is_an_error():
    src = """textile t {
      cell 4 mm x 4 mm
      thickness 0.2 mm
      genus w { direction x; tows 2; section area 0.12 mm2 aspect 10; path plateau clearance 0.05 mm }
      genus f { direction y; tows 2; section area 0.12 mm2 aspect 10; profile z 0 }
      crossings w/f pattern plain
    }"""
    with pytest.raises(TextileError) as info:
        parse_architecture(src)
    msg = str(info.value)
    assert "cannot clear f" in msg and "within the thickness 0.2 mm" in msg and "outside" in msg


# ---------------------------------------------------------------------------- normal sections


def test_steep_binder_keeps_its_normal_thickness():
    arch = textile_dsl.load("orthogonal_3d")
    b = arch.genus("binder")
    z, area, aspect = b.profile("z"), b.profile("area"), b.profile("aspect")
    pts = np.array(z.points)
    s = np.r_[pts[:, 0], pts[0, 0] + b.period]
    v = np.r_[pts[:, 1], pts[0, 1]]
    slope = np.diff(v) / np.diff(s)
    i = int(np.argmax(np.abs(slope)))
    mid = 0.5 * (s[i] + s[i + 1])
    phi = np.arctan(abs(slope[i]))
    assert np.degrees(phi) > 30  # a steep leg
    h_grid = float(ellipse_height(area(mid), aspect(mid)))
    assert h_grid * np.cos(phi) == pytest.approx(float(ellipse_height(0.1005, 5)), rel=1e-9)
    # on the crossings the section is the normal one
    assert float(area(1.5)) == pytest.approx(0.1005)


def test_inclination_warning():
    src = """textile t {
      cell 1.2 mm x 4 mm
      genus w1 { direction y; tows 2; section area 0.05 mm2 aspect 2 }
      genus w2 { direction y; tows 2; section area 0.05 mm2 aspect 2 }
      genus b { direction x; tows 2; section area 0.02 mm2 aspect 2; path plateau }
      layers w1 > w2
      crossings b/layers [[0, 2]]
    }"""
    arch = parse_architecture(src)
    rep = _report(arch, cells=(1, 1))
    steep = [w for w in rep.warnings if "inclined" in w.message]
    assert steep and steep[0].tows[0].startswith("b") and steep[0].data["inclination"] > MAX_INCLINATION_DEG


# ---------------------------------------------------------------------------- checker noise


def test_no_noise_findings_for_touching_and_side_by_side_tows():
    from textile_dsl.topology.check.geometry import TOUCH_TOL

    assert TOUCH_TOL >= 5e-5  # nothing can print as "interpenetrate by 0.0000 mm"
    # two parallel stacked layers whose tows overlap only at their flanks: the elliptical sections
    # clear each other although the full heights (0.113 mm apart needed) would not
    src = """textile t {
      cell 4 mm x 4 mm
      thickness 1 mm
      genus a { direction x; tows 2; offset 0.5 mm; section area 0.1 mm2 aspect 10; profile z 0.08 }
      genus b { direction x; tows 2; offset 1.45 mm; section area 0.1 mm2 aspect 10; profile z 0 }
      crossings a over b
    }"""
    rep = check_topology(textile_dsl.compile(parse_architecture(src), cells=(2, 2)))
    assert rep.ok and not rep.warnings, rep.format()
    # equal z values say so
    same = src.replace("profile z 0.08", "profile z 0").replace("offset 1.45 mm", "offset 0.6 mm")
    rep = check_topology(textile_dsl.compile(parse_architecture(same), cells=(2, 2)))
    assert rep.errors and all("below" not in e.message for e in rep.errors)
    assert any("at the same level" in e.message for e in rep.errors)


# ---------------------------------------------------------------------------- explain


@pytest.mark.parametrize("name", bundled_names())
def test_explain_compiles_to_the_same_model_and_topology(name):
    arch = textile_dsl.load(name)
    text = core_text(arch)
    again = parse_architecture(text)
    assert again.model_dump() == arch.model_dump()
    a, b = textile_dsl.compile(arch, cells=(2, 1)), textile_dsl.compile(again, cells=(2, 1))
    for key, va in a.to_arrays().items():
        vb = b.to_arrays()[key]
        assert np.array_equal(np.asarray(va), np.asarray(vb)), key
    code = "\n".join(ln.split("#")[0] for ln in text.splitlines())
    assert "layers" not in code and "path " not in code  # the core language only

    def strip(t: str) -> list[str]:
        return [ln.split("#")[0].rstrip() for ln in t.splitlines() if ln.split("#")[0].strip()]

    assert strip(core_text(again)) == strip(text)  # explaining the explanation: same statements


@pytest.mark.parametrize("name", bundled_names())
def test_explain_names_every_template_override_block_and_ply(name):
    """Every bundled file: each genus made from a template, a shared block, 'alternate' or a ply
    is announced above its block in the expanded file, with what it overrides."""
    arch = textile_dsl.load(name)
    text = core_text(arch)
    lines = text.splitlines()
    for g in arch.genera:
        k = lines.index(f"  genus {g.name} {{")
        notes = []
        while lines[k - 1].startswith("  # "):
            k -= 1
            notes.append(lines[k][4:])
        o = g.origin
        if o is None:
            continue
        if o.like:
            assert f"from template '{o.like}', overriding {', '.join(o.overrides) or 'nothing'}" in notes
        if o.shared:
            assert any(n.startswith("declared in one block with ") for n in notes), notes
        if o.alternate_of is not None:
            assert (
                f"block {o.variant + 1} of {o.variants} of 'alternate' in genus '{o.alternate_of}'" in notes
            )
        if o.ply is not None:
            assert any(n.startswith(f"from ply '{o.ply}'") for n in notes), notes
    # the files that use templates say so, with their overrides
    expected = {
        "plain_weave": "# from template 'warp', overriding direction",
        "triaxial_braid": "# from template 'axial', overriding direction, spacing, offset",
        "layer_to_layer": "# from template 'b1', overriding offset",
        "hybrid_plain": "# block 2 of 2 of 'alternate' in genus 'warp'",
        "laminate_plain_2ply": "# from ply 'top'",
    }
    if name in expected:
        assert expected[name] in text


@pytest.mark.parametrize("name", bundled_names())
def test_explain_gives_the_same_specimen_bytes(name, tmp_path):
    from textile_dsl.cli import main

    exp = tmp_path / "x.tex"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["explain", name, "-o", str(exp)]) == 0
    outs = {}
    for label, src in (("source", name), ("explained", str(exp))):
        out = tmp_path / f"{label}.npz"
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["generate", src, "--seed", "7", "-o", str(out)]) == 0
        outs[label] = dict(np.load(out, allow_pickle=False))
    a, b = outs["source"], outs["explained"]
    assert set(a) == set(b)
    for key in a:
        if key == "architecture_source":  # the text itself differs, by design
            continue
        assert a[key].tobytes() == b[key].tobytes(), key


def test_explain_cli_prints_notes(capsys):
    from textile_dsl.cli import main

    assert main(["explain", "orthogonal_3d"]) == 0
    out = capsys.readouterr().out
    assert "# z path derived from the crossings (plateau" in out
    assert "implied by the layer stack" in out and "from the depth table 'binder/layers'" in out
    assert "thickness" in out and "# derived" in out


# ---------------------------------------------------------------------------- fuzzing


_MUTATIONS = [
    ("path plateau", "path wobbly"),
    ("path plateau", "path plateau clearance -1 mm"),
    ("path plateau", "path plateau clearance 1 mm clearance 2 mm"),
    ("[[0, 4], [4, 0]]", "[[0, 5], [4, 0]]"),
    ("[[0, 4], [4, 0]]", "[[0, 1.5], [4, 0]]"),
    ("[[0, 4], [4, 0]]", "[[over, under], [4, 0]]"),
    ("[[0, 4], [4, 0]]", "[[0, 4, 0], [4, 0, 4]]"),
    ("layers w1 >", "layers w1 > w1 >"),
    ("layers w1 >", "layers nope >"),
    ("layers w1 >", "layers binder > w1 >"),
    ("cell 6 mm x 4 mm", "cell 6 mm x 4 mm\n  thickness 0.5 mm"),
    ("cell 6 mm x 4 mm", "cell 6 mm x 4 mm\n  crossings w1 under w4"),
    ("binder/layers", "binder/nolayers"),
    ("binder/layers", "w1/layers"),
]


@pytest.mark.parametrize(("old", "new"), _MUTATIONS)
def test_mutated_files_give_positioned_errors(old, new):
    src = (
        Path(textile_dsl.__file__).resolve().parent.parent / "architectures" / "orthogonal_3d.tex"
    ).read_text()
    assert old in src
    with pytest.raises(TextileError) as info:
        parse_architecture(src.replace(old, new, 1))
    assert str(info.value)  # a message, never a traceback


def test_random_derived_files_never_crash():
    """Random stacks, paths and depth tables: each loads (then checks clean) or is refused cleanly."""
    rng = np.random.default_rng(5)
    loaded = 0
    for _ in range(60):
        n_layers = int(rng.integers(2, 5))
        tows = int(rng.choice([2, 4]))
        ar = float(rng.uniform(3, 10))
        lines = ["textile r {", f"  cell {3 * tows} mm x {2 * tows} mm"]
        if rng.random() < 0.3:
            lines.append(f"  thickness {rng.uniform(0.2, 3):.3f} mm")
        for i in range(n_layers):
            lines.append(f"  genus w{i} {{ direction y; tows {tows}; section area 0.2 mm2 aspect {ar:.2f} }}")
        shape = rng.choice(["plateau", "smooth"])
        lines.append(
            f"  genus b {{ direction x; tows {tows}; offset 1 mm; section area 0.05 mm2 aspect 4; "
            f"path {shape} clearance {rng.uniform(0, 0.02):.3f} mm }}"
        )
        lines.append(
            "  layers " + " > ".join(f"w{i}" for i in range(n_layers)) + f" gap {rng.uniform(0, 0.1):.3f} mm"
        )
        cols = int(rng.choice([1, 2, tows]))
        table = [
            [int(rng.integers(0, n_layers + 1)) for _ in range(cols)] for _ in range(int(rng.choice([1, 2])))
        ]
        lines.append(f"  crossings b/layers {table}")
        lines.append("}")
        src = "\n".join(lines)
        try:
            arch = parse_architecture(src)
        except TextileError:
            continue
        loaded += 1
        rep = _report(arch, cells=(1, 1))
        assert rep.ok, src + "\n" + rep.format()
        assert not [
            w
            for w in rep.warnings
            if w.rule in ("geometry", "stacked-geometry") and "inclined" not in w.message
        ], src + "\n" + rep.format()
    assert loaded > 20


def test_derived_triaxial_braid_has_the_bundled_orderings():
    """Derived paths along +-60 deg bias tows through triple points: the bundled orderings, no
    geometry finding."""
    derived = textile_dsl.load(str(DATA / "triaxial_braid_derived.tex"))
    bundled = textile_dsl.load("triaxial_braid")
    a, b = textile_dsl.compile(derived, cells=(2, 2)), textile_dsl.compile(bundled, cells=(2, 2))
    for field in ("Oz", "Orho", "crossings", "crossing_xy", "tow_offset", "genus", "tow_names"):
        assert np.array_equal(np.asarray(getattr(a, field)), np.asarray(getattr(b, field))), field
    rep = check_topology(a, rules=(*DEFAULT_RULES, "sections"))
    assert rep.ok and not rep.warnings, rep.format()
    plus = derived.genus("plus").profile("z")
    assert max(v for _, v in plus.points) > 0.12  # over the axial tows at the triple points
    # the same derived paths and phases as the bundled file's 'let' and template spelling
    for name in ("plus", "minus"):
        g, h = derived.genus(name), bundled.genus(name)
        assert g.profile("z") == h.profile("z") and (g.phase, g.shift) == (h.phase, h.shift)


def test_stack_implies_a_binders_rules_with_inner_layers():
    """A binder ordered with the top and bottom layers of a column: over w1 implies over w2, w3;
    under w4 implies under them; where it is neither, the rule stays missing."""
    src = (
        Path(textile_dsl.__file__).resolve().parent.parent / "architectures" / "orthogonal_3d.tex"
    ).read_text()
    two = src.replace(
        "  crossings binder/layers [[0, 4], [4, 0]]",
        "  crossings binder/w1 [[over, under], [under, over]]\n  crossings binder/w4 [[over, under], [under, over]]",
    )
    a, b = parse_architecture(two), textile_dsl.load("orthogonal_3d")
    da, db = a.model_dump(), b.model_dump()
    for d in (da, db):
        d["crossings"].sort(key=lambda r: (r["a"], r["b"]))
    assert da == db  # the same rules (in another order) and the same derived geometry
    notes = {(r.a, r.b): r.note for r in a.crossings}
    assert notes[("binder", "w2")] == "implied by the layer stack's columns"
    gap = src.replace(
        "  crossings binder/layers [[0, 4], [4, 0]]",
        "  crossings binder/w1 [[over, under], [under, over]]\n  crossings binder/w4 [[over, over], [over, over]]",
    )
    with pytest.raises(TextileError, match="genera 'w2' and 'binder' cross but no crossing rule orders them"):
        parse_architecture(gap)


def test_automatic_derivation_never_refuses_a_file():
    """A file that asks for no path keeps z = 0 where no path can be derived (here: the bias
    period is not a period of the interlacing along the tows), as it did before."""
    src = """textile braid { cell 14.142135623730951 x 14.142135623730951; thickness 0.4
      genus plus { direction 45 deg; tows 2; spacing 5; period 14.142135623730951; section area 0.11 aspect 10 }
      genus minus { direction -45 deg; tows 2; spacing 5; period 14.142135623730951; section area 0.11 aspect 10 }
      crossings plus/minus [[over, under], [under, over]] }"""
    arch = parse_architecture(src)
    assert arch.genus("plus").profile("z").points == [(0.0, 0.0)]
    assert "no z path derived automatically" in arch.genus("plus").notes[0]
    with pytest.raises(TextileError, match="do not follow one z path"):
        parse_architecture(src.replace("aspect 10 }", "aspect 10; path plateau }"))


def test_explain_reports_origins():
    """Templates' overrides, alternate blocks and plies are named in the expanded file."""
    from textile_dsl.cli import main

    src = """textile t {
  cell 4 mm x 4 mm
  genus warp { direction x; tows 2; section area 0.12 mm2 aspect 10; path plateau }
  genus weft like warp { direction y }
  crossings warp/weft pattern plain
}
"""
    arch = parse_architecture(src)
    text = core_text(arch)
    assert "# from template 'warp', overriding direction" in text
    assert parse_architecture(text).model_dump() == arch.model_dump()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["explain", "hybrid_plain"]) == 0
    assert "# block 1 of 2 of 'alternate' in genus 'warp'" in buf.getvalue()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["explain", "laminate_plain_2ply"]) == 0
    assert "# from ply 'top'" in buf.getvalue()


def test_hybrid_glass_warps_get_their_own_crimp():
    arch = textile_dsl.load("hybrid_plain")
    carbon, glass = arch.genus("warp_1"), arch.genus("warp_2")
    a_c = max(abs(v) for _, v in carbon.profile("z").points)
    a_g = max(abs(v) for _, v in glass.profile("z").points)
    h_c, h_g = float(ellipse_height(0.12, 10)), float(ellipse_height(0.1257, 6.25))
    assert a_c == pytest.approx(h_c / 2) and a_g == pytest.approx(h_g / 2)  # each clears the weft
