"""Step 5: smoothing of the corrected z surfaces along the fibre direction (Section 3.4(c)).

The Markov chain (grid-scale jumps) and the z-ordering (rigid point-wise moves, steps where
a correction starts or ends) leave irregularities of a few grid spacings that fibres could
not follow.  Each tow's mid-surface is smoothed with the modified moving box (±1, four
recursions) along its nominal fibre direction only -- never across it, so transverse
irregularities (fibre-fibre shear, Fig. 2(c)) stay.  The along-fibre neighbour of record
(row r, column c) on row r±1 is at column ``c ± drift`` (drift = the nominal centreline's
shift in columns per row: 0 for a tow along a grid axis, fractional for a bias tow,
linearly interpolated); the box is truncated where a neighbour does not exist.  The box
acts on ``mid - systematic z`` and, as in the modified moving box, the fluctuation is
rescaled per tow so that its RMSD is conserved (the systematic curve is not flattened, the
stochastic RMSD is not reduced).  Interval lengths are kept, so section areas are exactly
unchanged.

Constraint (no new interpenetration, no lost contact): at every multiply occupied grid
point the pre-smoothing stacking (intervals sorted by z, non-overlapping after z-ordering,
zero-length records included) must still be non-overlapping in the same order after
smoothing, and the intervals that touched before smoothing (the z-ordering's contacts,
within :data:`CONTACT_TOL`) must still touch.  At points where either fails, the smoothed
intervals are re-corrected: runs of touching or overlapping neighbours in that order are
re-stacked contiguously (lengths and the run's centre of mass kept,
:func:`restack_in_order`), so a contact moves as one block by the mean of its members'
smoothing; if that ever failed, all records of the point would be restored to their
pre-smoothing values.  Since every pairwise Eq. (6) state at a point is preserved (up to
gaps closing into contacts), no ordering, interpenetration or overhang condition can be
created, and a zero-length record stays on its side of every other tow.

Notes
-----
O(records * recursions) gathers, vectorised.
"""

from __future__ import annotations

import numpy as np

from textile_dsl._util import segment_ids
from textile_dsl.generator.discretize import Records
from textile_dsl.generator.torus import Torus
from textile_dsl.generator.zorder import group_points, size_classes
from textile_dsl.geometry import Z_TOL

__all__ = ["smooth_surfaces", "fibre_neighbours", "restack_in_order", "CONTACT_TOL"]

#: two intervals at a point whose ends are this close (mm) touch: a z-contact (ours; the
#: z-ordering makes its contacts exactly contiguous, so any tolerance far below the grid's
#: z resolution gives the same contacts)
CONTACT_TOL = 1e-9


def fibre_neighbours(
    rec: Records, topology, grid, which: np.ndarray | None = None, torus: Torus | None = None
):
    """Along-fibre neighbours of records ``which`` (default all) on rows r-1 and r+1.

    Returns, for k = -1, +1, (i0, i1, w0, w1, ok): the two records bracketing the
    neighbour position (linear interpolation weights w0, w1, zero where missing) and
    whether it exists; ``i1``/``w1`` are None when no tow is oblique to the grid, and ``w0``
    is then ``ok`` itself (a boolean 0/1 weight).  Indices are int32.

    With ``torus`` (a periodic-deviation specimen, :mod:`.torus`) the neighbourhood wraps
    around the specimen: the neighbour on row r+-1 is the record, in whichever specimen tow,
    of the section one position further or back on the torus loop, at the column ``c +- drift``
    taken modulo the number of columns.

    Notes
    -----
    O(records): the neighbour section of section s is s +- 1, so everything about it is looked
    up per section and gathered once per record (int32 throughout, no int64 temporaries).
    With ``torus``, O(records log records): one sort of the records' (class, column) keys.
    """
    if torus is not None:
        return _torus_neighbours(rec, topology, grid, which, torus)
    S = len(rec.sec_count)
    # sections are sorted by (tow, row) and every tow has one section per marching row
    # (possibly empty), so section (t, r + k) is section (t, r) + k: no dense table needed
    rs = np.repeat(np.arange(S, dtype=np.int32), rec.sec_count)
    if which is not None:
        rs = rs[which]
        c = np.where(rec.sec_axis[rs] == 0, rec.j[which], rec.i[which]).astype(np.int32)
    else:
        c = np.where(rec.sec_axis[rs] == 0, rec.j, rec.i).astype(np.int32)
    start = rec.sec_start
    ax = rec.sec_axis
    n = np.asarray(topology.tow_normal, dtype=float)
    # columns per row of the nominal centreline
    dr = np.where(ax == 0, grid.dx, grid.dy)
    dc = rec.sec_dc
    nm = np.where(ax == 0, n[rec.sec_tow, 0], n[rec.sec_tow, 1])
    ncr = np.where(ax == 0, n[rec.sec_tow, 1], n[rec.sec_tow, 0])
    drift_s = -nm / ncr * dr / dc
    oblique = bool(np.any(drift_s != 0))
    nrow_s = np.where(ax == 0, grid.nx, grid.ny)
    srange = np.arange(S)
    row = rec.sec_row.astype(np.int64)
    out: list[tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray | None, np.ndarray]] = []
    for k in (-1, 1):
        okr = (row + k >= 0) & (row + k < nrow_s)
        s2c = np.where(okr, srange + k, 0)
        # per section: the neighbour section's column range [c0, c1) and record offset (st - c0)
        c0 = np.where(okr, rec.sec_col0[s2c], 0).astype(np.int32)
        c1 = np.where(okr, rec.sec_col0[s2c] + rec.sec_count[s2c], 0).astype(np.int32)
        off = (start[s2c] - rec.sec_col0[s2c]).astype(np.int32)
        if not oblique:
            c0r = c0[rs]
            inside = c >= c0r
            del c0r
            inside &= c < c1[rs]
            i0 = off[rs]
            i0 += c
            i0[~inside] = 0
            out.append((i0, None, inside, None, inside))
            continue
        cf = c + k * drift_s[rs]
        f0 = np.floor(cf).astype(np.int32)
        fr = cf - f0
        del cf
        idx = []
        c0r, c1r, offr = c0[rs], c1[rs], off[rs]
        for cc in (f0, f0 + 1):
            inside = (cc >= c0r) & (cc < c1r)
            idx.append(np.where(inside, offr + cc, -1))
        del c0r, c1r, offr, f0
        w0 = np.where(idx[0] >= 0, 1.0 - fr, 0.0)
        w1 = np.where(idx[1] >= 0, fr, 0.0)
        tot = w0 + w1
        # renormalise when only one of the two interpolation points exists
        good = tot > 1e-12
        w0 = np.where(good, w0 / np.where(good, tot, 1.0), 0.0)
        w1 = np.where(good, w1 / np.where(good, tot, 1.0), 0.0)
        out.append((np.maximum(idx[0], 0), np.maximum(idx[1], 0), w0, w1, good))
    return out


def _torus_neighbours(rec: Records, topology, grid, which, torus: Torus):
    """:func:`fibre_neighbours` on the torus: looked up by (section class, column mod N)."""
    rs_all = segment_ids(rec.sec_count)
    ax = rec.sec_axis
    col_all = np.where(ax[rs_all] == 0, rec.j, rec.i).astype(np.int64)
    ncol = int(max(grid.nx, grid.ny))
    cls = torus.cls
    key = cls[rs_all] * ncol + col_all
    order = np.argsort(key, kind="stable")
    ks = key[order]
    del key
    rs = rs_all if which is None else rs_all[which]
    c = col_all if which is None else col_all[which]
    del rs_all, col_all
    n = np.asarray(topology.tow_normal, dtype=float)
    dr = np.where(ax == 0, grid.dx, grid.dy)
    nm = np.where(ax == 0, n[rec.sec_tow, 0], n[rec.sec_tow, 1])
    ncr = np.where(ax == 0, n[rec.sec_tow, 1], n[rec.sec_tow, 0])
    drift_s = -nm / ncr * dr / rec.sec_dc
    oblique = bool(np.any(drift_s != 0))
    nc_s = np.where(ax == 0, grid.ny, grid.nx).astype(np.int64)

    def find(target):
        p = np.minimum(np.searchsorted(ks, target), max(len(ks) - 1, 0))
        ok = ks[p] == target if len(ks) else np.zeros(len(target), bool)
        return np.where(ok, order[p], 0).astype(np.int32), ok

    out: list[tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray | None, np.ndarray]] = []
    for k in (-1, 1):
        base = torus.shifted(k)[rs] * ncol
        nc = nc_s[rs]
        if not oblique:
            i0, ok = find(base + c % nc)
            out.append((i0, None, ok, None, ok))
            continue
        cf = c + k * drift_s[rs]
        f0 = np.floor(cf).astype(np.int64)
        fr = cf - f0
        (i0, ok0), (i1, ok1) = find(base + f0 % nc), find(base + (f0 + 1) % nc)
        w0 = np.where(ok0, 1.0 - fr, 0.0)
        w1 = np.where(ok1, fr, 0.0)
        tot = w0 + w1
        good = tot > 1e-12
        w0 = np.where(good, w0 / np.where(good, tot, 1.0), 0.0)
        w1 = np.where(good, w1 / np.where(good, tot, 1.0), 0.0)
        out.append((i0, i1, w0, w1, good))
    return out


def restack_in_order(lo: np.ndarray, hi: np.ndarray, joined: np.ndarray | None = None):
    """Make (P, k) intervals, listed bottom to top, non-overlapping in that order.

    Runs of consecutive overlapping intervals are merged into blocks (and blocks that then
    overlap merge again, at most k - 1 times); each block is re-stacked contiguously with
    its members' lengths and its centre of mass unchanged (as in Section 3.4(b)).

    Parameters
    ----------
    lo, hi : ndarray of float, (P, k)
        Intervals, each row listed bottom to top.
    joined : ndarray of bool, (P, k - 1), optional
        Consecutive pairs that must end up contiguous (contacts to keep): they start in one
        block whether they overlap or not.

    Returns
    -------
    lo, hi : ndarray of float, (P, k)
        The re-stacked intervals (copies).

    Notes
    -----
    O(P k^2) at worst (at most k merging rounds of O(P k)).
    """
    lo, hi = lo.copy(), hi.copy()
    P, k = lo.shape
    if k < 2 or P == 0:
        return lo, hi
    sep = np.ones((P, k - 1), bool) if joined is None else ~joined
    ln = hi - lo
    m1 = 0.5 * (hi * hi - lo * lo)
    mid = 0.5 * (hi + lo)
    cs = np.cumsum(ln, axis=1)
    cs_ex = np.concatenate([np.zeros((P, 1)), cs[:, :-1]], axis=1)
    rows = (np.arange(P) * k)[:, None]
    pending = joined is not None and bool(joined.any())  # joined blocks are re-stacked at least once
    for _ in range(k):
        viol = hi[:, :-1] > lo[:, 1:] + Z_TOL
        if not viol.any() and not pending:
            break
        pending = False
        sep &= ~viol
        bid = np.concatenate([np.zeros((P, 1), np.int64), np.cumsum(sep, axis=1)], axis=1)
        gid = (rows + bid).ravel()
        n = P * k
        L = np.bincount(gid, ln.ravel(), minlength=n)
        M1 = np.bincount(gid, m1.ravel(), minlength=n)
        cnt = np.bincount(gid, minlength=n)
        mm = np.bincount(gid, mid.ravel(), minlength=n) / np.maximum(cnt, 1)
        centre = np.where(L > 0, M1 / np.where(L > 0, L, 1.0), mm)
        base = centre - 0.5 * L
        off = np.full(n, np.inf)
        np.minimum.at(off, gid, cs_ex.ravel())
        multi = (cnt[gid] > 1).reshape(P, k)
        new_lo = (base[gid] + (cs_ex.ravel() - off[gid])).reshape(P, k)
        new_hi = (base[gid] + (cs.ravel() - off[gid])).reshape(P, k)
        lo = np.where(multi, new_lo, lo)
        hi = np.where(multi, new_hi, hi)
    return lo, hi


def smooth_surfaces(
    rec: Records,
    sys_z: np.ndarray,
    key: np.ndarray | None,
    topology,
    grid,
    recursions: int = 4,
    groups=None,
    torus: Torus | None = None,
):
    """Smooth the tows' mid-surfaces along the fibres (in place), then enforce the stacking order.

    Parameters
    ----------
    rec : Records
        The corrected records (after z-ordering).
    sys_z : ndarray (R,)
        Systematic z of each record's section (the genus profile, no deviation): the
        modified moving box acts on ``mid - sys_z`` and conserves its RMSD per tow.
    key : ndarray (R,) or None
        Grid point of each record (``i * Ny + j``); only read when ``groups`` is not given.
    groups : (order, starts, sizes), optional
        Records grouped by grid point (:func:`~.zorder.group_points` of ``key``).
    torus : Torus, optional
        A periodic-deviation specimen's torus (:mod:`.torus`): the moving box wraps around the
        specimen (:func:`fibre_neighbours`) and the RMSD is conserved per torus tow (a loop, of
        possibly several specimen tows) instead of per specimen tow, so that the specimen stays
        one period of a periodic textile.

    Returns
    -------
    dict
        Counters: points re-corrected, points restored, records changed.
    """
    info = {"smoothing_points_restored": 0, "smoothing_points_recorrected": 0, "smoothing_records_changed": 0}
    R = len(rec.zlo)
    if R == 0 or recursions <= 0:
        return info
    # full-length float buffers, reused in place (same operations and operands as the plain
    # expressions, so the same bits): res, two for the recursion, one scratch
    res = np.add(rec.zlo, rec.zhi)
    res *= 0.5  # mid
    res -= sys_z
    nb = fibre_neighbours(rec, topology, grid, torus=torus)
    cnt = np.ones(R, np.uint8)  # 1 + neighbours present (1-3): exact, and cast to float on division
    for *_, g in nb:
        cnt += g
    bufs = (np.empty(R), np.empty(R))
    tmp = np.empty(R)
    d = res
    for it in range(recursions):
        acc = bufs[it % 2]
        np.copyto(acc, d)
        for i0, i1, w0, w1, _g in nb:  # weights are 0 where the neighbour is missing
            np.take(d, i0, out=tmp)
            tmp *= w0
            acc += tmp
            if i1 is not None:
                np.take(d, i1, out=tmp)
                tmp *= w1
                acc += tmp
        acc /= cnt
        d = acc
    del nb, cnt, bufs
    # modified moving box: per tow, rescale the fluctuation so that its RMSD is conserved
    if torus is None:
        nt = topology.n_tows
        tow = rec.tow
    else:  # one group per torus tow: its records over the box are one period of it
        nt = torus.n_tows
        tow = torus.tow[segment_ids(rec.sec_count)]
    n = np.bincount(tow, minlength=nt).astype(float)
    nn = np.maximum(n, 1.0)
    m0 = np.bincount(tow, res, minlength=nt) / nn
    m1 = np.bincount(tow, d, minlength=nt) / nn
    np.take(m0, tow, out=tmp)
    np.subtract(res, tmp, out=tmp)
    tmp *= tmp
    v0 = np.bincount(tow, tmp, minlength=nt) / nn
    np.take(m1, tow, out=tmp)
    np.subtract(d, tmp, out=tmp)
    tmp *= tmp
    v1 = np.bincount(tow, tmp, minlength=nt) / nn
    scale = np.where(v1 > 0, np.sqrt(v0 / np.where(v1 > 0, v1, 1.0)), 1.0)
    # d = m1[tow] + (d - m1[tow]) * scale[tow]; new_mid = sys_z + d
    np.take(m1, tow, out=tmp)
    d -= tmp
    d *= scale[tow]
    d += tmp
    d += sys_z  # new_mid
    half = tmp
    np.subtract(rec.zhi, rec.zlo, out=half)
    half *= 0.5
    lo_new = np.subtract(d, half, out=res)
    hi_new = np.add(d, half, out=d)
    del half, tmp, d, res
    # validity: the pre-smoothing stacking order must still hold at every point; where it does not,
    # re-correct: re-stack the offending runs contiguously in that order (lengths and centre of
    # mass of each run kept); restore the point only if that fails
    if groups is None:
        if key is None:
            raise TypeError("the grid point key is needed when the grouping is not given")
        groups = group_points(key)
    order, starts, sizes = groups
    restored = recorrected = 0
    zkey = np.multiply(rec.zhi, 1e-6)
    zkey += rec.zlo  # rec.zlo + 1e-6 * rec.zhi
    for _k, I in size_classes(order, starts, sizes, zkey):
        lo_p, hi_p = lo_new[I], hi_new[I]
        # contacts before smoothing (touching within CONTACT_TOL, zero-length records included)
        joined = np.abs(rec.zlo[I[:, 1:]] - rec.zhi[I[:, :-1]]) <= CONTACT_TOL
        bad = np.any(hi_p[:, :-1] > lo_p[:, 1:] + Z_TOL, axis=1)
        bad |= np.any(joined & (lo_p[:, 1:] != hi_p[:, :-1]), axis=1)
        del lo_p, hi_p
        if not bad.any():
            continue
        Ib = I[bad]
        jb = joined[bad]
        lo_b, hi_b = restack_in_order(lo_new[Ib], hi_new[Ib], jb)
        still = np.any(hi_b[:, :-1] > lo_b[:, 1:] + Z_TOL, axis=1)
        still |= np.any(jb & (lo_b[:, 1:] != hi_b[:, :-1]), axis=1)
        lo_b[still], hi_b[still] = rec.zlo[Ib[still]], rec.zhi[Ib[still]]
        lo_new[Ib], hi_new[Ib] = lo_b, hi_b
        recorrected += int((~still).sum())
        restored += int(still.sum())
    info["smoothing_points_recorrected"] = recorrected
    info["smoothing_points_restored"] = restored
    info["smoothing_records_changed"] = int(np.count_nonzero((lo_new != rec.zlo) | (hi_new != rec.zhi)))
    rec.zlo, rec.zhi = lo_new, hi_new
    return info
