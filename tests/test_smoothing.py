"""Direct tests of the smoothing step (textile_dsl.generator.smoothing, Section 3.4(c)).

The step moves each record's interval rigidly in z: the modified moving box (+-1, four
recursions) acts on ``mid - sys_z`` along the fibre only, the fluctuation is rescaled per tow so
that its RMSD is conserved, and points where the pre-smoothing stacking would be broken are
re-stacked in that order.  The tests build records by hand (tows along x, one section per grid
row) so that each property is seen on its own, then run the step on a real braid (bias tows).
"""

from __future__ import annotations

import numpy as np
import pytest

from textile_dsl.generator.discretize import Records
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.smoothing import fibre_neighbours, restack_in_order, smooth_surfaces
from textile_dsl.generator.verify import check_occupancy
from textile_dsl.geometry import Z_TOL


class _Topo:
    """What the smoothing step reads of a topology: the number of tows and their normals."""

    def __init__(self, normals):
        self.tow_normal = np.asarray(normals, float)
        self.n_tows = len(self.tow_normal)


def _tows_along_x(mid, half, col0):
    """Records of tows along x (axis 0): ``mid[t]``, ``half[t]`` of shape (nx, w) give the interval
    of tow t on grid row r (x_r) at column ``col0[t] + c``."""
    tow, i, j, lo, hi = [], [], [], [], []
    st, sr, c0, cnt = [], [], [], []
    for t, (m, h) in enumerate(zip(mid, half)):
        nx, w = m.shape
        for r in range(nx):
            st.append(t), sr.append(r), c0.append(col0[t]), cnt.append(w)
            for c in range(w):
                tow.append(t), i.append(r), j.append(col0[t] + c)
                lo.append(m[r, c] - h[r, c]), hi.append(m[r, c] + h[r, c])
    S = len(st)
    rec = Records(
        np.array(tow, np.int32),
        np.array(i, np.int32),
        np.array(j, np.int32),
        np.array(lo, float),
        np.array(hi, float),
        np.array(st, np.int32),
        np.array(sr, np.int32),
        np.zeros(S, np.int8),
        np.array(c0, np.int64),
        np.array(cnt, np.int64),
        np.ones(S),
        np.zeros(S),
        np.full(S, 0.1),
    )
    rec.sec_area = rec.section_area()
    return rec


def _smooth(rec, ny, nx, sys_z=None, n_tows=1):
    grid = make_grid((0.1 * nx, 0.1 * ny), grid=(nx, ny))
    topo = _Topo([[0.0, 1.0]] * n_tows)
    key = rec.i.astype(np.int64) * ny + rec.j
    sys_z = np.zeros(len(rec.tow)) if sys_z is None else sys_z
    before = (rec.zlo.copy(), rec.zhi.copy())
    info = smooth_surfaces(rec, sys_z, key, topo, grid)
    return before, info


def _bumpy(nx=40, w=5, seed=0, amp=0.05, noise=0.02):
    """A low-frequency along-fibre wave plus row-to-row noise (mid), constant half thickness."""
    rng = np.random.default_rng(seed)
    r = np.arange(nx)[:, None]
    mid = amp * np.sin(2 * np.pi * r / nx) + noise * rng.standard_normal((nx, 1)) + np.zeros((1, w))
    return mid, np.full((nx, w), 0.05)


def _roughness(rec, nx, w):
    """Mean |second difference| of the mid-surface along the fibre, relative to its RMSD."""
    m = (0.5 * (rec.zlo + rec.zhi)).reshape(nx, w)
    return np.abs(np.diff(m, 2, axis=0)).mean() / m.std()


def test_a_flat_tow_is_left_unchanged():
    mid, half = np.zeros((30, 6)), np.full((30, 6), 0.06)
    rec = _tows_along_x([mid], [half], [3])
    (lo0, hi0), info = _smooth(rec, ny=12, nx=30)
    np.testing.assert_array_equal(rec.zlo, lo0)
    np.testing.assert_array_equal(rec.zhi, hi0)
    assert info["smoothing_records_changed"] == 0


def test_a_constant_offset_from_the_systematic_profile_is_kept():
    """The box averages of a constant are that constant: a tow lying 0.01 mm above its systematic
    curve everywhere stays there (the curve itself is never flattened)."""
    nx, w = 30, 4
    sys_mid = 0.04 * np.cos(2 * np.pi * np.arange(nx) / nx)[:, None] + np.zeros((1, w))
    rec = _tows_along_x([sys_mid + 0.01], [np.full((nx, w), 0.05)], [2])
    sys_z = sys_mid.ravel()
    (lo0, hi0), _ = _smooth(rec, ny=10, nx=nx, sys_z=sys_z)
    np.testing.assert_allclose(rec.zlo, lo0, atol=1e-15)
    np.testing.assert_allclose(rec.zhi, hi0, atol=1e-15)


def test_interval_lengths_and_section_areas_are_kept():
    mid, half = _bumpy()
    half = half * (1 + 0.3 * np.random.default_rng(1).random(half.shape))  # uneven thickness
    rec = _tows_along_x([mid], [half], [0])
    area0 = rec.section_area()
    (lo0, hi0), info = _smooth(rec, ny=8, nx=40)
    assert info["smoothing_records_changed"] > 0
    np.testing.assert_allclose(rec.zhi - rec.zlo, hi0 - lo0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.section_area(), area0, rtol=1e-13)


def test_rmsd_of_the_deviation_is_conserved_and_the_tow_gets_smoother():
    nx, w = 40, 5
    mid, half = _bumpy(nx, w)
    rec = _tows_along_x([mid], [half], [0])
    rough0 = _roughness(rec, nx, w)
    _smooth(rec, ny=8, nx=nx)
    new_mid = 0.5 * (rec.zlo + rec.zhi)
    assert new_mid.std() == pytest.approx(mid.std(), rel=1e-12)  # modified moving box: RMSD kept
    assert _roughness(rec, nx, w) < 0.5 * rough0


def test_repeated_smoothing_converges_to_a_smooth_tow():
    """Each pass damps the row-to-row noise more than the long wave and restores the RMSD: passes
    change the tow less and less, towards the smooth wave of the same RMSD."""
    nx, w = 40, 3
    mid, half = _bumpy(nx, w, noise=0.03)
    rec = _tows_along_x([mid], [half], [0])
    changes, rough = [], [_roughness(rec, nx, w)]
    for _ in range(6):
        (lo0, _hi0), _ = _smooth(rec, ny=6, nx=nx)
        changes.append(np.abs(rec.zlo - lo0).max())
        rough.append(_roughness(rec, nx, w))
    assert all(b < a for a, b in zip(changes, changes[1:]))
    assert all(b <= a for a, b in zip(rough, rough[1:]))
    assert changes[-1] < 0.2 * changes[0]
    assert (0.5 * (rec.zlo + rec.zhi)).std() == pytest.approx(mid.std(), rel=1e-12)


def test_smoothing_acts_along_the_fibre_never_across_it():
    """A profile that varies across the tow only (fibre-fibre shear, Fig. 2(c)) is not touched."""
    nx, w = 25, 7
    across = 0.02 * np.array([0, 1, -1, 2, -2, 1, 0], float)
    rec = _tows_along_x([np.zeros((nx, 1)) + across], [np.full((nx, w), 0.04)], [1])
    (lo0, hi0), _ = _smooth(rec, ny=10, nx=nx)
    np.testing.assert_allclose(rec.zlo, lo0, atol=1e-15)
    np.testing.assert_allclose(rec.zhi, hi0, atol=1e-15)


def test_smoothing_never_creates_interpenetration_and_keeps_the_stacking_order():
    """Two stacked tows sharing every point, in contact, with independent bumps: smoothing each on
    its own would make them overlap; the step re-stacks those points in the old order."""
    nx, w = 40, 5
    rng = np.random.default_rng(3)
    h = 0.04
    dev = 0.02 * rng.standard_normal((2, nx, 1)) + np.zeros((1, 1, w))
    low = dev[0]
    high = low + 2 * h + np.maximum(dev[1] - dev[0], 0.0)  # in contact or apart, never overlapping
    rec = _tows_along_x([low, high], [np.full((nx, w), h)] * 2, [0, 0])
    (lo0, hi0), info = _smooth(rec, ny=6, nx=nx, n_tows=2)
    assert info["smoothing_points_recorrected"] > 0  # the constraint did bind
    assert info["smoothing_points_restored"] == 0
    a, b = rec.tow == 0, rec.tow == 1
    assert np.all(rec.zhi[a] <= rec.zlo[b] + Z_TOL)  # tow 0 still under tow 1 at every point
    np.testing.assert_allclose(rec.zhi - rec.zlo, hi0 - lo0, atol=1e-15)
    Oz = np.array([[0, -1], [1, 0]], np.int8)
    chk = check_occupancy(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, Oz, np.array([0, 1]), 6)
    assert chk.overlaps == 0 and chk.order_errors == 0


def test_restack_in_order_keeps_lengths_order_and_centre_of_mass():
    rng = np.random.default_rng(7)
    P, k = 200, 4
    lo = rng.random((P, k))
    ln = 0.1 + rng.random((P, k))
    lo, hi = restack_in_order(lo, lo + ln)
    np.testing.assert_allclose(hi - lo, ln, atol=1e-13)
    assert np.all(hi[:, :-1] <= lo[:, 1:] + Z_TOL)
    # one block: three overlapping intervals are stacked contiguously about their centre of mass
    lo1, hi1 = np.array([[0.0, 0.1, 0.2]]), np.array([[0.3, 0.5, 0.4]])
    m1 = np.sum(hi1**2 - lo1**2) / (2 * np.sum(hi1 - lo1))
    lo2, hi2 = restack_in_order(lo1, hi1)
    np.testing.assert_allclose(hi2 - lo2, hi1 - lo1, atol=1e-15)
    np.testing.assert_allclose(lo2[0, 1:], hi2[0, :-1], atol=1e-15)
    assert np.sum(hi2**2 - lo2**2) / (2 * np.sum(hi2 - lo2)) == pytest.approx(m1, abs=1e-15)
    # intervals already in order are not moved
    sep_lo, sep_hi = np.array([[0.0, 1.0, 2.0]]), np.array([[0.5, 1.5, 2.5]])
    out = restack_in_order(sep_lo, sep_hi)
    np.testing.assert_array_equal(out[0], sep_lo) and np.testing.assert_array_equal(out[1], sep_hi)


def test_fibre_neighbours_of_a_tow_along_x_are_the_next_rows():
    nx, w = 5, 3
    rec = _tows_along_x([np.zeros((nx, w))], [np.full((nx, w), 0.05)], [2])
    grid = make_grid((0.5, 0.6), grid=(nx, 6))
    (i0m, i1m, w0m, _, okm), (i0p, i1p, w0p, _, okp) = fibre_neighbours(rec, _Topo([[0.0, 1.0]]), grid)
    assert i1m is None and i1p is None  # no oblique tow: no interpolation
    r, c = rec.i, rec.j
    # neighbour on row r - 1 (exists for r > 0), same column
    np.testing.assert_array_equal(okm, r > 0)
    np.testing.assert_array_equal(r[i0m[okm]], r[okm] - 1)
    np.testing.assert_array_equal(c[i0m[okm]], c[okm])
    np.testing.assert_array_equal(okp, r < nx - 1)
    np.testing.assert_array_equal(r[i0p[okp]], r[okp] + 1)
    np.testing.assert_array_equal(c[i0p[okp]], c[okp])
    assert np.all(w0m[~okm] == 0) and np.all(w0p[~okp] == 0)


def test_on_a_braid_with_bias_tows_smoothing_keeps_lengths_and_creates_no_interpenetration(monkeypatch):
    """The real step inside the pipeline, on the triaxial braid (tows at +-60 deg: interpolated
    along-fibre neighbours): lengths kept, no overlap and no O^(z) error added."""
    import textile_dsl
    from textile_dsl.generator import pipeline

    cap = {}
    orig = pipeline.smooth_surfaces

    def wrap(rec, sys_z, key, topology, grid, **kw):
        Oz, genus = np.asarray(topology.Oz), np.asarray(topology.genus)
        args = (Oz, genus, grid.ny)
        cap["pre"] = check_occupancy(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, *args)
        cap["len"] = rec.zhi - rec.zlo
        cap["oblique"] = fibre_neighbours(rec, topology, grid)[0][1] is not None
        out = orig(rec, sys_z, key, topology, grid, **kw)
        cap["post"] = check_occupancy(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, *args)
        cap["len_after"] = rec.zhi - rec.zlo
        cap["info"] = out
        return out

    monkeypatch.setattr(pipeline, "smooth_surfaces", wrap)
    pipeline.generate(textile_dsl.compile(textile_dsl.load("triaxial_braid"), cells=(1, 1)), rng=2)
    assert cap["oblique"] and cap["info"]["smoothing_records_changed"] > 0
    np.testing.assert_allclose(cap["len_after"], cap["len"], atol=1e-12)
    assert cap["pre"].overlaps == 0 and cap["post"].overlaps == 0
    assert cap["post"].order_errors <= cap["pre"].order_errors


def _restack_by_bincount(lo, hi, joined):
    """The re-stacking as block sums over block ids (``bincount``, from 0.0, member by member):
    the formulation :func:`restack_in_order` must reproduce bit for bit."""
    lo, hi = lo.copy(), hi.copy()
    P, k = lo.shape
    sep = ~joined
    ln, m1, mid = hi - lo, 0.5 * (hi * hi - lo * lo), 0.5 * (hi + lo)
    cs = np.cumsum(ln, axis=1)
    cs_ex = np.concatenate([np.zeros((P, 1)), cs[:, :-1]], axis=1)
    pending = bool(joined.any())
    for _ in range(k):
        viol = hi[:, :-1] > lo[:, 1:] + Z_TOL
        if not viol.any() and not pending:
            break
        pending = False
        sep &= ~viol
        gid = (
            (np.arange(P) * k)[:, None] + np.concatenate([np.zeros((P, 1), int), np.cumsum(sep, 1)], 1)
        ).ravel()
        n = P * k
        L, M1 = np.bincount(gid, ln.ravel(), n), np.bincount(gid, m1.ravel(), n)
        cnt = np.bincount(gid, minlength=n)
        mm = np.bincount(gid, mid.ravel(), n) / np.maximum(cnt, 1)
        base = np.where(L > 0, M1 / np.where(L > 0, L, 1.0), mm) - 0.5 * L
        off = np.full(n, np.inf)
        np.minimum.at(off, gid, cs_ex.ravel())
        multi = (cnt[gid] > 1).reshape(P, k)
        lo = np.where(multi, (base[gid] + (cs_ex.ravel() - off[gid])).reshape(P, k), lo)
        hi = np.where(multi, (base[gid] + (cs.ravel() - off[gid])).reshape(P, k), hi)
    return lo, hi


def test_restack_in_order_gives_the_bits_of_block_sums():
    """Ties, zero lengths, signed zeros, joined pairs and blocks that merge again: the scans along
    the stack add the same operands in the same order as sums over block ids."""
    rng = np.random.default_rng(11)
    for _ in range(300):
        P, k = int(rng.integers(1, 40)), int(rng.integers(2, 9))
        lo = np.cumsum(rng.choice([0.0, -0.0, 0.1, -0.05, 0.2, -0.3], size=(P, k)), axis=1)
        hi = lo + rng.choice([0.0, -0.0, 0.05, 0.1, 0.3, 0.6], size=(P, k))
        joined = rng.random((P, k - 1)) < 0.3
        got = restack_in_order(lo, hi, joined)
        want = _restack_by_bincount(lo, hi, joined)
        assert got[0].tobytes() == want[0].tobytes() and got[1].tobytes() == want[1].tobytes()


@pytest.mark.parametrize("periodic", [False, True])
def test_fibre_neighbours_missing_index_changes_only_the_missing_neighbours(monkeypatch, periodic):
    """On every bundled architecture (open and on the torus): the index given to a missing
    neighbour is ``missing`` and nothing else changes; present neighbours are records of the same
    tow direction on the next or previous row."""
    import textile_dsl
    from textile_dsl._util import bundled_names
    from textile_dsl.generator import pipeline

    cap = {}
    orig = pipeline.smooth_surfaces

    def spy(rec, sys_z, key, topology, grid, **kw):
        cap["args"] = (rec, topology, grid, kw.get("torus"))
        return orig(rec, sys_z, key, topology, grid, **kw)

    monkeypatch.setattr(pipeline, "smooth_surfaces", spy)
    for name in bundled_names():
        pipeline.generate(textile_dsl.compile(textile_dsl.load(name), cells=(1, 1)), rng=4, periodic=periodic)
        rec, topology, grid, torus = cap["args"]
        R = len(rec.zlo)
        a = fibre_neighbours(rec, topology, grid, torus=torus)
        b = fibre_neighbours(rec, topology, grid, torus=torus, missing=R)
        rs = np.repeat(np.arange(len(rec.sec_count)), rec.sec_count)
        for (i0, i1, w0, w1, ok), (j0, j1, v0, v1, okb) in zip(a, b):
            np.testing.assert_array_equal(ok, okb)
            np.testing.assert_array_equal(w0, v0)
            assert (w1 is None) == (v1 is None) and (w1 is None or np.array_equal(w1, v1))
            for x, y, w in ((i0, j0, w0), (i1, j1, w1)):
                if x is None:
                    continue
                has = np.asarray(w, float) != 0
                np.testing.assert_array_equal(x[has], y[has])
                assert np.all(y[x != y] == R) and np.all(x[x != y] == 0)
                nb = rs[x[has]]
                np.testing.assert_array_equal(rec.sec_axis[nb], rec.sec_axis[rs[has]])
            assert ok.any(), name
