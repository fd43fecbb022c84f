"""The bundled architectures: valid, physically sensible, periodic, and as the paper describes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import textile_dsl
from textile_dsl._util import bundled_names
from textile_dsl.geometry import ellipse_height, ellipse_width, genus_frame
from textile_dsl.topology.check import check_topology
from textile_dsl.topology.compiler import genus_profile
from textile_dsl.topology.tables import format_ordering

#: every bundled architecture (the paper's three and the ones written with derived geometry)
NAMES = bundled_names()


@pytest.fixture(scope="module", params=NAMES)
def arch(request):
    return textile_dsl.load(request.param)


def _z(t, m, xy):
    g = t.genus_of(m)
    s = np.asarray(xy) @ t.tow_direction[m] - t.tow_phase[m]
    return float(genus_profile(g, "z")(s))


def test_passes_checker_without_errors_or_warnings(arch):
    for cells in [(2, 2), (3, 1)]:
        rep = check_topology(textile_dsl.compile(arch, cells=cells))
        assert rep.ok, rep.format()
        assert not rep.warnings, rep.format()
        assert rep.checked["crossovers"] > 0


#: the paper's exemplar and its two companions: aspect ratio ~10, widths 1-2 mm (Sec. 4.1)
PAPER = ("plain_weave", "angle_interlock_loose", "triaxial_braid")
#: the exemplar at the packing density of a real preform (issue 12) and its calibrated file: wefts
#: wider than the paper's 1-2 mm (2.5 mm in their 3 mm pitch, aspect 6.25), the warp's grid-plane sections
#: flatter on its inclined ramps (ar cos(phi))
DENSE = ("angle_interlock", "angle_interlock_calibrated")


def _target(g, v):
    """The architecture as described: the target curve (a calibrated file's inputs differ from it)."""
    return g.target_profiles.get(v) or genus_profile(g, v)


def test_sections_are_sensible(arch):
    # the others: binders and stuffers are narrower and rounder; grid-plane sections of a derived
    # path's inclined legs have a smaller aspect ratio (ar cos(phi), docs/language.md)
    name = Path(arch.source_file or "").stem
    lo_ar, lo_w = (8.0, 1.0) if name in PAPER else (5.0, 1.0) if name in DENSE else (2.5, 0.4)
    for g in arch.genera:
        area = [v for _, v in _target(g, "area").points]
        aspect = [v for _, v in _target(g, "aspect").points]
        cos = 1.0  # a written normal section: its grid-plane aspect is ar cos(phi) on a derived ramp
        if any(n.startswith("area and aspect: the written normal section") for n in g.notes):
            zp = g.profile("z").points
            sz = np.array([p[0] for p in zp] + [zp[0][0] + g.period])
            vz = np.array([p[1] for p in zp] + [zp[0][1]])
            cos = float(np.cos(np.arctan(np.abs(np.diff(vz) / np.diff(sz)).max())))
        assert lo_ar * cos <= min(aspect) + 1e-12 and max(aspect) <= 12.0  # aspect ratio ~10
        w = ellipse_width(np.array(area)[:, None], np.array(aspect)[None, :])
        assert lo_w <= w.min()
        if name in DENSE:  # wide, but every tow within its pitch: no nominal overlap of neighbours
            s = np.linspace(0.0, g.period, 2001)
            assert ellipse_width(_target(g, "area")(s), _target(g, "aspect")(s)).max() <= g.spacing
        else:
            assert w.max() <= 2.0  # widths 1-2 mm
        if name in PAPER and cos == 1.0:
            h = ellipse_height(np.array(area)[:, None], np.array(aspect)[None, :])
            z = np.abs([v for _, v in _target(g, "z").points]) + h.max() / 2
        else:  # section heights where they are (a derived leg is high where it is inclined)
            s = np.linspace(0.0, g.period, 2001)
            h = ellipse_height(_target(g, "area")(s), _target(g, "aspect")(s))
            z = np.abs(_target(g, "z")(s)) + h / 2
        assert z.max() <= arch.thickness / 2 + 1e-9  # inside the nominal thickness


def test_translation_by_a_cell_is_a_symmetry(arch):
    """Cell translations map crossings onto crossings of the same genera, ordering and z."""
    t = textile_dsl.compile(arch, cells=(3, 3))
    lx, ly = arch.cell
    lookup = {}
    for (m, n), xy in zip(t.crossings, t.crossing_xy):
        lookup[(round(xy[0], 6), round(xy[1], 6), int(t.genus[m]), int(t.genus[n]))] = (int(m), int(n))
    checked = 0
    for (m, n), xy in zip(t.crossings, t.crossing_xy):
        for shift in ([lx, 0.0], [0.0, ly]):
            q = xy + shift
            key = (round(q[0], 6), round(q[1], 6), int(t.genus[m]), int(t.genus[n]))
            if key not in lookup:
                assert not (q[0] < t.size[0] - 1e-6 and q[1] < t.size[1] - 1e-6), (xy, shift)
                continue
            m2, n2 = lookup[key]
            assert t.Oz[m, n] == t.Oz[m2, n2]
            assert _z(t, m, xy) == pytest.approx(_z(t, m2, q), abs=1e-6)
            assert _z(t, n, xy) == pytest.approx(_z(t, n2, q), abs=1e-6)
            checked += 1
    assert checked > 0


# ---------------------------------------------------------------------------------------------
# plain weave


def test_plain_weave_six_by_six_is_fig3():
    t = textile_dsl.compile(textile_dsl.load("plain_weave"), size=(6, 6))
    assert t.n_tows == 6 and [int(np.sum(t.genus == g)) for g in (0, 1)] == [3, 3]
    assert len(t.crossings) == 9
    # every warp alternates over/under along its length and every weft too (1/1 interlacing)
    Ozb = t.Oz[:3, 3:]
    assert np.all(Ozb[:, 1:] == -Ozb[:, :-1]) and np.all(Ozb[1:, :] == -Ozb[:-1, :])


# ---------------------------------------------------------------------------------------------
# angle interlock (Sec. 4.1, Fig. 2(c), Tables 1-3)

TABLE3 = {  # genus: {variable: (sigma, zeta)}; xi is y for warps and x for wefts
    "warp": {
        "xi": (0.021, 3.5),
        "z": (0.034, 3.65),
        "area": (0.017, 3.4),
        "aspect": (0.787, 10.6),
        "angle": (0.89, 4.2),
    },
    "top_weft": {
        "xi": (0.068, 3.4),
        "z": (0.029, 5.3),
        "area": (0.010, 3.1),
        "aspect": (0.302, 20.3),
        "angle": (0.775, 7.9),
    },
    "center_weft": {
        "xi": (0.077, 3.9),
        "z": (0.016, 5.9),
        "area": (0.015, 3.4),
        "aspect": (0.706, 16.7),
        "angle": (0.925, 16.6),
    },
    "bottom_weft": {
        "xi": (0.071, 4.0),
        "z": (0.024, 4.5),
        "area": (0.015, 3.8),
        "aspect": (0.337, 6.3),
        "angle": (0.939, 13.1),
    },
}


@pytest.fixture(scope="module")
def interlock():
    return textile_dsl.load("angle_interlock")


def test_interlock_lattice_is_the_papers(interlock):
    assert interlock.cell == (12.0, 6.0)
    assert interlock.genus_names == ["warp", "top_weft", "center_weft", "bottom_weft"]
    w = interlock.genus("warp")
    assert (w.tows, w.spacing, w.period, w.shift) == (
        4,
        1.5,
        12.0,
        3.0,
    )  # lambda_x/4 spacing 1.5 = lambda_y/4
    for name in ["top_weft", "center_weft", "bottom_weft"]:
        g = interlock.genus(name)
        assert (g.tows, g.spacing, g.period, g.shift) == (4, 3.0, 6.0, -1.5)


def test_interlock_table3(interlock):
    for gname, vals in TABLE3.items():
        g = interlock.genus(gname)
        for var, (sigma, zeta) in vals.items():
            assert g.sigma(var) == pytest.approx(sigma) and g.zeta(var) == pytest.approx(zeta), (gname, var)


def test_interlock_unit_cell_tables_1_2(interlock):
    t = textile_dsl.compile(interlock, cells=(1, 1))
    assert t.n_tows == 16
    assert [int(np.sum(t.genus == g)) for g in range(4)] == [4, 4, 4, 4]
    blocks = [np.nonzero(t.genus == g)[0] for g in range(4)]
    for a in range(4):
        for b in range(4):
            Z = t.Oz[np.ix_(blocks[a], blocks[b])]
            R = t.Orho[np.ix_(blocks[a], blocks[b])]
            if a == b:  # Table 1: 0 within a genus; Table 2: the four within-genus regions are filled
                assert not Z.any()
                assert np.all(R[~np.eye(4, dtype=bool)] != 0)
            else:  # Table 1: the six pairings of different genera are filled; Table 2: 0 across genera
                assert np.all(Z != 0) and not R.any()
    top, center, bottom = blocks[1:]
    assert np.all(t.Oz[np.ix_(top, center)] == 1)
    assert np.all(t.Oz[np.ix_(center, bottom)] == 1)
    assert np.all(t.Oz[np.ix_(top, bottom)] == 1)
    text = format_ordering(t, "z", half=True)
    for g in interlock.genus_names:
        assert g in text.splitlines()[1]  # genus block headers


def test_interlock_circulant_crossings(interlock):
    """O^(z)[warp k, weft c] depends only on q = (c - k) mod 4: the warp's level at that column."""
    t = textile_dsl.compile(interlock, cells=(2, 2))
    level = {}  # q -> (vs top, vs center, vs bottom)
    warps = np.nonzero(t.genus == 0)[0]
    for m in warps:
        k = int(t.tow_index[m])
        for gi in (1, 2, 3):
            for n in np.nonzero(t.genus == gi)[0]:
                q = (int(t.tow_index[n]) - k) % 4
                level.setdefault((q, gi), set()).add(int(t.Oz[m, n]))
    assert all(len(v) == 1 for v in level.values())
    rel = {q: tuple(level[(q, gi)].pop() for gi in (1, 2, 3)) for q in range(4)}
    assert rel == {
        0: (1, 1, 1),  # above the top weft
        1: (-1, 1, 1),  # between top and center
        2: (-1, -1, -1),  # below the bottom weft
        3: (-1, -1, 1),
    }  # between center and bottom


def test_interlock_warp_traverses_thickness_once_per_period(interlock):
    w = interlock.genus("warp")
    z = genus_profile(w, "z")
    s = (np.arange(2400) + 0.5) * w.period / 2400
    zs = z(s)
    sg = np.sign(zs)
    assert int(np.sum(sg != np.roll(sg, 1))) == 2  # down through the mid-plane once, up once
    top_surface = genus_profile(interlock.genus("top_weft"), "z").mean()
    bottom_surface = genus_profile(interlock.genus("bottom_weft"), "z").mean()
    assert zs.max() > top_surface and zs.min() < bottom_surface


# ---------------------------------------------------------------------------------------------
# triaxial braid


@pytest.fixture(scope="module")
def braid():
    return textile_dsl.load("triaxial_braid")


def test_braid_cell_consistent_with_bias_spacing(braid):
    lx, ly = braid.cell
    for g in braid.genera:
        fr = genus_frame(g.direction)
        for shift in ([lx, 0.0], [0.0, ly]):
            steps = (np.asarray(shift) @ fr.n) / g.spacing
            assert steps == pytest.approx(round(steps), abs=1e-6)  # whole tows
    assert {round(genus_frame(g.direction).angle) for g in braid.genera} == {0, 60, -60}


def test_braid_triple_points_stack_acyclically(braid):
    t = textile_dsl.compile(braid, cells=(2, 2))
    gid = {str(n): i for i, n in enumerate(t.genus_names)}
    axial = np.nonzero(t.genus == gid["axial"])[0]
    triples = trapped = between = 0
    for (m, n), xy in zip(t.crossings, t.crossing_xy):
        gm, gn = t.genus[m], t.genus[n]
        if {gm, gn} != {gid["plus"], gid["minus"]}:
            continue
        p, q = (m, n) if gm == gid["plus"] else (n, m)
        on_axial = axial[np.abs(t.tow_offset[axial] - xy[1]) < 1e-6]
        if len(on_axial):
            a = on_axial[0]
            triples += 1
            # plus over axial over minus and plus over minus: a chain, no cycle
            assert t.Oz[p, a] == 1 and t.Oz[a, q] == 1 and t.Oz[p, q] == 1
            trapped += 1
        else:
            between += 1
            assert t.Oz[q, p] == 1  # minus over plus between the axial tows (1/1 diamond)
    assert triples > 0 and between > 0 and trapped == triples
    rep = check_topology(t, rules=("stacking",))
    assert rep.ok and rep.checked["stacking sets"] >= triples // 2


def test_braid_bias_tows_interlace_one_over_one_under(braid):
    t = textile_dsl.compile(braid, cells=(3, 3))
    gid = {str(n): i for i, n in enumerate(t.genus_names)}
    n_checked = 0
    for m in np.nonzero(t.genus == gid["plus"])[0]:
        seq = []
        for (a, b), xy in zip(t.crossings, t.crossing_xy):
            if m not in (a, b):
                continue
            other = b if a == m else a
            if t.genus[other] == gid["minus"]:
                seq.append((float(xy @ t.tow_direction[m]), int(t.Oz[m, other])))
        rel = [r for _, r in sorted(seq)]
        assert all(a == -b for a, b in zip(rel, rel[1:]))  # over, under, over, ...
        n_checked += len(rel) >= 3
    assert n_checked > 0


@pytest.mark.parametrize("name", NAMES)
def test_nominal_sections_never_interpenetrate(name):
    """Stricter than the crossover test: sections compared at every grid point two genera share."""
    t = textile_dsl.compile(textile_dsl.load(name), cells=(2, 2))
    rep = check_topology(t, rules=("sections",), grid_spacing=0.05)
    assert rep.checked["section pairs"] > 1000
    assert not rep.warnings, rep.format()


def test_plain_weave_plateaus_clear_the_sections():
    """The plain weave's plateau z profiles (+-0.065 mm over 1.2 mm around each crossover) keep the
    nominal sections apart; the straight profile it used before (peaks +-0.07 at s = 1, 3) did not.
    (The file's first version, tests/data/legacy/: the bundled file now derives its plateaus.)"""
    arch = textile_dsl.load(Path(__file__).parent / "data" / "legacy" / "plain_weave.tex")
    warp = arch.genus("warp")
    assert warp.profiles["z"](0.4) == warp.profiles["z"](1.6) == pytest.approx(0.065)
    h = ellipse_height(0.12, 10.0)
    assert 2 * 0.065 > h  # a clearance at the crossover centre
    rep = check_topology(textile_dsl.compile(arch, cells=(1, 1)), rules=("sections",), grid_spacing=0.05)
    assert rep.ok and not rep.warnings, rep.format()
    lin = arch.model_copy(deep=True)
    for g, sign in ((lin.genus("warp"), 1), (lin.genus("weft"), -1)):
        g.profiles["z"] = g.profiles["z"].model_copy(
            update={"points": [(1.0, sign * 0.07), (3.0, -sign * 0.07)]}
        )
    rep = check_topology(textile_dsl.compile(lin, cells=(1, 1)), rules=("sections",), grid_spacing=0.05)
    assert rep.ok and len(rep.warnings) == 4  # one per crossover, by less than a tenth of the height
    assert all(0 < w.data["max"] < 0.1 * h for w in rep.warnings)
