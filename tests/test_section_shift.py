"""Step 4 with rigid sections (issue 12): z-ordering anchored on the thinnest section."""

import numpy as np
import pytest

import textile_dsl
from textile_dsl._util import bundled_names
from textile_dsl.generator.cycles import break_cycles
from textile_dsl.generator.discretize import Records, discretize
from textile_dsl.generator.edge_retreat import edge_retreat
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.section_shift import zorder_sections
from textile_dsl.generator.trial import trial_sections
from textile_dsl.generator.verify import check_occupancy
from textile_dsl.generator.zorder import ANCHOR_TOL, group_points, zorder


def test_zorder_anchor_keeps_the_anchor_and_stacks_the_others_on_it():
    Oz = np.array([[0, 1, 1], [-1, 0, 1], [-1, -1, 0]], np.int8)  # 0 above 1 above 2
    genus = np.array([0, 1, 2])
    # two tows: the thin tow 0 (anchor) overlaps the thick tow 1 below it
    lo, hi = np.array([0.9, 0.0]), np.array([1.0, 1.0])
    nlo, nhi, _ = zorder(lo, hi, np.arange(2), np.zeros(2, np.int64), Oz, genus, anchor=np.array([0.1, 1.0]))
    assert nlo[0] == 0.9 and nhi[0] == pytest.approx(1.0, abs=1e-15)  # the anchor keeps its interval
    assert nhi[1] == 0.9 and nhi[1] - nlo[1] == pytest.approx(1.0)  # the other stacks on it
    # the same pair with the thick tow as the anchor: the thin one goes on top of it
    nlo, nhi, _ = zorder(lo, hi, np.arange(2), np.zeros(2, np.int64), Oz, genus, anchor=np.array([1.0, 0.1]))
    assert (nlo[1], nhi[1]) == (0.0, 1.0) and nlo[0] == 1.0
    # three tows, the middle one the anchor (the batch of k = 3 points)
    lo, hi = np.array([0.5, 0.4, -0.2]), np.array([1.5, 0.5, 0.45])
    nlo, nhi, _ = zorder(
        lo, hi, np.arange(3), np.zeros(3, np.int64), Oz, genus, anchor=np.array([2.0, 0.1, np.inf])
    )
    assert nlo[1] == 0.4 and nhi[1] == pytest.approx(0.5, abs=1e-15)
    assert nlo[0] == nhi[1] and nhi[2] == nlo[1]
    np.testing.assert_allclose(nhi - nlo, hi - lo, atol=1e-15)
    # a zero-length record is never an anchor: the centre-of-mass rule then
    lo, hi = np.array([0.5, 0.0]), np.array([0.5, 1.0])
    a = zorder(lo, hi, np.arange(2), np.zeros(2, np.int64), Oz, genus, anchor=np.array([0.0, np.inf]))
    b = zorder(lo, hi, np.arange(2), np.zeros(2, np.int64), Oz, genus)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


@pytest.mark.parametrize("k", [2, 3])
def test_priorities_closer_than_the_tolerance_are_a_tie_won_by_the_lowest(k):
    """Equal nominal thicknesses differ by round-off (1e-17 mm), which differs between a specimen
    and its tiling: within ANCHOR_TOL they are a tie, and the lowest member keeps its place,
    whichever way the round-off goes."""
    Oz = np.array([[0, 1, 1], [-1, 0, 1], [-1, -1, 0]], np.int8)  # 0 above 1 above 2
    genus = np.arange(3)
    lo, hi = np.array([0.9, 0.0, -0.9])[:k], np.array([1.9, 1.0, 0.1])[:k]
    low = k - 1  # the lowest record (tow k - 1 is below the others)
    results = []
    for eps in (1e-17, -1e-17, 0.4 * ANCHOR_TOL, -0.4 * ANCHOR_TOL):
        prio = np.full(k, 0.1)
        prio[low] += eps
        nlo, nhi, _ = zorder(lo, hi, np.arange(k), np.zeros(k, np.int64), Oz, genus, anchor=prio)
        assert nlo[low] == lo[low] and nhi[low] == pytest.approx(hi[low], abs=1e-15)  # it stays
        results.append((nlo, nhi))
    for nlo, nhi in results[1:]:
        np.testing.assert_array_equal(nlo, results[0][0])
        np.testing.assert_array_equal(nhi, results[0][1])
    # a real difference (above the tolerance) still decides
    prio = np.full(k, 0.1)
    prio[0] -= 10 * ANCHOR_TOL
    nlo, nhi, _ = zorder(lo, hi, np.arange(k), np.zeros(k, np.int64), Oz, genus, anchor=prio)
    assert nlo[0] == lo[0] and nhi[0] == pytest.approx(hi[0], abs=1e-15)


def _two_tows(tilt):
    """A thin tilted section (tow 0, 0.1 mm) on a thick flat one (tow 1, 0.5 mm), row 0, columns 0-9."""
    n = 10
    col = np.arange(n)
    lo0 = 0.45 + tilt * col
    tow = np.repeat([0, 1], n).astype(np.int32)
    i = np.zeros(2 * n, np.int32)
    j = np.tile(col, 2).astype(np.int32)
    zlo = np.concatenate([lo0, np.zeros(n)])
    zhi = np.concatenate([lo0 + 0.1, np.full(n, 0.5)])
    rec = Records(
        tow, i, j, zlo, zhi,
        np.array([0, 1], np.int32), np.zeros(2, np.int32), np.zeros(2, np.int8),
        np.zeros(2, np.int64), np.array([n, n], np.int64), np.ones(2), np.zeros(2), np.full(2, 0.1),
    )  # fmt: skip
    rec.sec_area = rec.section_area()
    return rec


def test_zorder_sections_translates_the_thin_section_and_the_thick_one_conforms():
    Oz = np.array([[0, 1], [-1, 0]], np.int8)
    genus = np.array([0, 1])
    rec = _two_tows(0.01)
    lo0, hi0 = rec.zlo.copy(), rec.zhi.copy()
    groups = group_points(rec.i.astype(np.int64) * 10 + rec.j)
    # the point-wise rule bends the thin section: its displacements differ from column to column
    plo, _, _ = zorder(lo0, hi0, rec.tow, None, Oz, genus, groups=groups)
    assert np.ptp((plo - lo0)[:10]) > 0.01
    info = zorder_sections(rec, Oz, genus, groups)
    d = (rec.zlo - lo0)[:10]
    assert np.ptp(d) < 1e-15 and d[0] > 0  # one rigid translation, upwards
    np.testing.assert_allclose(rec.zhi - rec.zlo, hi0 - lo0, atol=1e-15)  # lengths kept
    chk = check_occupancy(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, Oz, genus, 10)
    assert chk.overlaps == 0 and chk.order_errors == 0
    # where they touched the thick tow conforms to the thin one
    assert np.all(rec.zhi[10:] <= rec.zlo[:10] + 1e-15)
    assert info["zorder_sections_shifted"] == 2
    # nothing to correct: nothing moves
    rec = _two_tows(0.0)
    rec.zlo[:10] += 0.1
    rec.zhi[:10] += 0.1
    lo0 = rec.zlo.copy()
    info = zorder_sections(rec, Oz, genus, groups)
    np.testing.assert_array_equal(rec.zlo, lo0)
    assert info["zorder_sections_shifted"] == 0 and info["zorder_points"] == 0


@pytest.mark.parametrize("name", bundled_names())
def test_locally_thinnest_sections_move_rigidly(name):
    """A section thinner (mean interval length) than every other section it shares a point with
    keeps its shape in step 4: all its records move by one translation."""
    topo = textile_dsl.compile(textile_dsl.load(name), cells=(1, 1))
    g = make_grid(topo.size, spacing=0.1)
    genus = np.asarray(topo.genus, dtype=np.int64)
    n_rigid = n_moved = 0
    for seed in (1, 2):
        sec, _ = trial_sections(topo, g, np.random.SeedSequence(seed))
        rec = discretize(sec, g, topo.n_tows)
        rec, _, _ = edge_retreat(rec, genus, topo.Orho)
        rec, info = break_cycles(rec, topo.Oz, g.ny)
        _, groups = info.pop("groups")
        lo0, hi0 = rec.zlo.copy(), rec.zhi.copy()
        zorder_sections(rec, topo.Oz, genus, groups)
        chk = check_occupancy(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, topo.Oz, genus, g.ny, groups=groups)
        assert chk.overlaps == 0 and chk.order_errors == 0
        np.testing.assert_allclose(rec.zhi - rec.zlo, hi0 - lo0, rtol=0, atol=1e-12)
        S = len(rec.sec_count)
        rs = rec.rec_sec
        ln = hi0 - lo0
        thick = np.bincount(rs, ln, minlength=S) / np.maximum(rec.sec_count, 1)
        has_zero = np.bincount(rs, ln <= 1e-12, minlength=S) > 0
        # per section: the smallest mean thickness of the other sections at its points
        order, starts, sizes = groups
        pt = np.repeat(np.arange(len(starts)), sizes)
        recs = order
        tmin = np.full(len(starts), np.inf)
        tmin2 = np.full(len(starts), np.inf)
        np.minimum.at(tmin, pt, thick[rs[recs]])
        # second smallest: the smallest among records that are not the point's minimum
        ismin = thick[rs[recs]] == tmin[pt]
        nmin = np.bincount(pt, ismin, minlength=len(starts))
        np.minimum.at(tmin2, pt[~ismin], thick[rs[recs[~ismin]]])
        other = np.where(ismin & (nmin[pt] == 1), tmin2[pt], tmin[pt])  # thinnest other section
        alone = sizes[pt] == 1
        below = np.ones(S, bool)
        # thinner by more than the tie tolerance (closer priorities are a tie: zorder.ANCHOR_TOL)
        np.logical_and.at(below, rs[recs], alone | (thick[rs[recs]] < other - ANCHOR_TOL))
        d = rec.zlo - lo0
        mx, mn = np.full(S, -np.inf), np.full(S, np.inf)
        np.maximum.at(mx, rs, d)
        np.minimum.at(mn, rs, d)
        moved = (mx != 0) | (mn != 0)
        cand = below & moved & ~has_zero & (rec.sec_count > 0)
        assert np.all(mx[cand] - mn[cand] <= 1e-12), name
        n_rigid += int(cand.sum())
        n_moved += int(moved.sum())
    # exercised where step 4 acts between sections of different thickness (in satin_5 and
    # twill_2_2 every section has the same nominal thickness, so every contact is a tie)
    if name.startswith("angle_interlock") or name == "plain_weave":
        assert n_rigid > 0 and n_moved > 0
