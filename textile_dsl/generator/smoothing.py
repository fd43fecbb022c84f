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
O(records * recursions) gathers, vectorised, in cache-sized blocks; two full-length float
buffers (which end as the new intervals) plus int32 neighbour tables.  The per-tow sums and
the re-stacking add the same operands in the same order as sums over group ids
(``bincount``), so the output has the same bits as that formulation.
"""

from __future__ import annotations

import numpy as np

from textile_dsl._util import segment_offsets
from textile_dsl.generator.discretize import Records
from textile_dsl.generator.torus import Torus
from textile_dsl.generator.zorder import group_points
from textile_dsl.geometry import Z_TOL

__all__ = ["smooth_surfaces", "fibre_neighbours", "restack_in_order", "CONTACT_TOL"]

#: entries per block of the blocked loops, so that their temporaries stay in cache (ours: a
#: speed setting, no effect on the results)
_BLOCK = 1 << 15
#: records per block of the stacking checks (ours, likewise: larger blocks, fewer calls in the re-stacking)
_CHECK_BLOCK = 1 << 16
#: entries per chunk of the ranking of a point's records (ours: its tables stay in L2 cache)
_SORT_BLOCK = 1 << 14
#: largest k for which the records of a point are ranked by pairwise comparisons (ours; above
#: it a general stable sort is used, with the same result)
_RANK_K = 8

#: two intervals at a point whose ends are this close (mm) touch: a z-contact (ours; the
#: z-ordering makes its contacts exactly contiguous, so any tolerance far below the grid's
#: z resolution gives the same contacts)
CONTACT_TOL = 1e-9


def fibre_neighbours(
    rec: Records,
    topology,
    grid,
    which: np.ndarray | None = None,
    torus: Torus | None = None,
    missing: int = 0,
):
    """Along-fibre neighbours of records ``which`` (default all) on rows r-1 and r+1.

    Returns, for k = -1, +1, (i0, i1, w0, w1, ok): the two records bracketing the
    neighbour position (linear interpolation weights w0, w1, zero where missing) and
    whether it exists; ``i1``/``w1`` are None when no tow is oblique to the grid, and ``w0``
    is then ``ok`` itself (a boolean 0/1 weight).  Indices are int32; a missing neighbour's
    index is ``missing`` (its weight is 0).

    With ``torus`` (a periodic-deviation specimen, :mod:`.torus`) the neighbourhood wraps
    around the specimen: the neighbour on row r+-1 is the record, in whichever specimen tow,
    of the section one position further or back on the torus loop, at the column ``c +- drift``
    taken modulo the number of columns.

    Notes
    -----
    O(records): the neighbour section of section s is s +- 1, so everything about it is looked
    up per section and gathered once per record (int32 throughout, no int64 temporaries).  With
    no oblique tow, record r's neighbour is r plus a per-section offset, and the records without
    one (a prefix and a suffix of each section) are listed directly: one repeat and one add per
    record.
    With ``torus``, O(records log records): one sort of the records' (class, column) keys.
    """
    if torus is not None:
        return _torus_neighbours(rec, topology, grid, which, torus, missing)
    S = len(rec.sec_count)
    # sections are sorted by (tow, row) and every tow has one section per marching row
    # (possibly empty), so section (t, r + k) is section (t, r) + k: no dense table needed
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
    if not oblique and which is None:
        return _aligned_neighbours(rec, start, row, nrow_s, missing)
    rs = np.repeat(np.arange(S, dtype=np.int32), rec.sec_count)
    if which is not None:
        rs = rs[which]
        c = np.where(rec.sec_axis[rs] == 0, rec.j[which], rec.i[which]).astype(np.int32)
    else:
        c = np.where(rec.sec_axis[rs] == 0, rec.j, rec.i).astype(np.int32)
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
            i0[~inside] = missing
            out.append((i0, None, inside, None, inside))
            continue
        fr = c + k * drift_s[rs]  # the neighbour's fractional column, then its fraction
        f0 = np.floor(fr).astype(np.int32)
        fr -= f0
        c0r, c1r, offr = c0[rs], c1[rs], off[rs]
        # the two bracketing records (missing outside the neighbour section's columns) and weights
        idx, has = [], []
        for cc in (f0, f0 + 1):
            inside = cc >= c0r
            inside &= cc < c1r
            cc += offr
            cc[~inside] = missing
            idx.append(cc)
            has.append(inside)
        del c0r, c1r, offr, f0
        w0 = np.where(has[0], 1.0 - fr, 0.0)
        w1 = np.where(has[1], fr, 0.0)
        del fr, has
        # renormalise when only one of the two interpolation points exists
        den = w0 + w1
        good = den > 1e-12
        den[~good] = 1.0
        for w in (w0, w1):
            w /= den
            w[~good] = 0.0
        del den
        out.append((idx[0], idx[1], w0, w1, good))
    return out


def _aligned_neighbours(rec: Records, start, row, nrow_s, missing: int):
    """:func:`fibre_neighbours` of all records when every tow runs along a grid axis.

    Record r (offset o in section s) has its neighbour at ``r + delta_s`` in section s + k if
    its column is in that section's range, i.e. for o in ``[a_s, b_s)``; the others are a
    prefix and a suffix of the section, few, and are listed directly.
    """
    S = len(rec.sec_count)
    R = int(rec.sec_count.sum())
    cnt = rec.sec_count.astype(np.int64)
    col0 = rec.sec_col0.astype(np.int64)
    base = start - col0  # record of column c of section s: base[s] + c
    ar = np.arange(R, dtype=np.int32)
    out = []
    for k in (-1, 1):
        okr = (row + k >= 0) & (row + k < nrow_s)
        s2c = np.where(okr, np.arange(S) + k, 0)
        a_s = np.where(okr, np.clip(col0[s2c] - col0, 0, cnt), 0)
        b_s = np.where(okr, np.clip(col0[s2c] + cnt[s2c] - col0, 0, cnt), 0)
        b_s = np.maximum(a_s, b_s)
        i0 = np.repeat((base[s2c] - base).astype(np.int32), cnt)
        i0 += ar
        tail = cnt - b_s
        miss = np.concatenate(
            [
                np.repeat(start, a_s) + segment_offsets(a_s),
                np.repeat(start + b_s, tail) + segment_offsets(tail),
            ]
        )
        i0[miss] = missing
        inside = np.ones(R, bool)
        inside[miss] = False
        out.append((i0, None, inside, None, inside))
    return out


def _torus_neighbours(rec: Records, topology, grid, which, torus: Torus, missing: int):
    """:func:`fibre_neighbours` on the torus: looked up by (section class, column mod N).

    Per-record arrays are int32 except the sorted int64 keys (classes and columns fit int32;
    the records do, below :data:`~.discretize.MAX_RECORDS`).
    """
    ax = rec.sec_axis
    rs_all = np.repeat(np.arange(len(rec.sec_count), dtype=np.int32), rec.sec_count)
    col_all = np.where(ax[rs_all] == 0, rec.j, rec.i).astype(np.int32)
    ncol = int(max(grid.nx, grid.ny))
    key = torus.cls[rs_all] * ncol
    key += col_all
    order = np.argsort(key, kind="stable")
    ks = key[order]
    del key
    order = order.astype(np.int32)
    rs = rs_all if which is None else rs_all[which]
    c = col_all if which is None else col_all[which]
    del rs_all, col_all
    n = np.asarray(topology.tow_normal, dtype=float)
    dr = np.where(ax == 0, grid.dx, grid.dy)
    nm = np.where(ax == 0, n[rec.sec_tow, 0], n[rec.sec_tow, 1])
    ncr = np.where(ax == 0, n[rec.sec_tow, 1], n[rec.sec_tow, 0])
    drift_s = -nm / ncr * dr / rec.sec_dc
    oblique = bool(np.any(drift_s != 0))
    nc_s = np.where(ax == 0, grid.ny, grid.nx).astype(np.int32)
    find = _ClassColumns(ks, order, torus.n_classes, ncol, missing)
    out: list[tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray | None, np.ndarray]] = []
    for k in (-1, 1):
        T = torus.shifted(k).astype(np.int32)[rs]
        nc = nc_s[rs]
        if not oblique:
            col = c % nc
            del nc
            i0, ok = find(T, col)
            out.append((i0, None, ok, None, ok))
            continue
        cf = c + k * drift_s[rs]
        f0 = np.floor(cf).astype(np.int32)
        fr = cf - f0
        del cf
        (i0, ok0), (i1, ok1) = find(T, f0 % nc), find(T, (f0 + 1) % nc)
        del f0, nc, T
        w0 = np.where(ok0, 1.0 - fr, 0.0)
        w1 = np.where(ok1, fr, 0.0)
        del fr
        tot = w0 + w1
        good = tot > 1e-12
        w0 = np.where(good, w0 / np.where(good, tot, 1.0), 0.0)
        w1 = np.where(good, w1 / np.where(good, tot, 1.0), 0.0)
        out.append((i0, i1, w0, w1, good))
    return out


class _ClassColumns:
    """The first record (in ``order``) of each (class, column) key ``class * ncol + column``.

    ``ks`` are the records' keys sorted stably (``order`` the permutation).  Called as
    ``find(T, col)``: (record index, int32, ``missing`` where none; found).  It gives what
    ``searchsorted(ks, T * ncol + col)`` gives: in a class whose sorted columns are consecutive
    integers without repeats (a torus section's records, as a rule) the position is found by
    arithmetic; in the other classes by the binary search itself.
    """

    def __init__(self, ks: np.ndarray, order: np.ndarray, n_classes: int, ncol: int, missing: int):
        self.ks, self.order, self.ncol, self.missing = ks, order, ncol, missing
        R = len(ks)
        idx = np.int32 if R < 2**31 - 1 else np.int64
        cl = np.arange(n_classes + 1, dtype=np.int64)
        bounds = np.searchsorted(ks, cl * ncol)  # class T is ks[bounds[T]:bounds[T + 1]]
        self.bounds = bounds.astype(idx)
        self.n = np.diff(bounds).astype(idx)
        dense = self.n == 0
        if R:
            first = ks[np.minimum(bounds[:-1], R - 1)] - cl[:-1] * ncol
            last = ks[np.maximum(bounds[1:] - 1, 0)] - cl[:-1] * ncol
            # consecutive columns: no repeat inside the class, and as many columns as entries
            dense |= last - first == self.n - 1
            rep = np.flatnonzero(ks[1:] == ks[:-1])  # a repeat (rare): its class is not dense
            dense[np.searchsorted(bounds, rep, side="right") - 1] = False
            self.first = first.astype(np.int32)
        else:
            self.first = np.zeros(n_classes, np.int32)
        self.dense = dense

    def __call__(self, T: np.ndarray, col: np.ndarray):
        off = col - self.first[T]
        ok = off >= 0
        ok &= off < self.n[T]
        p = self.bounds[T]
        p += off
        del off
        out = self.order.take(p, mode="clip")
        del p
        out[~ok] = self.missing
        sparse = np.flatnonzero(~self.dense[T])
        if len(sparse):  # the binary search, for the classes with gaps or repeated columns
            ks = self.ks
            target = T[sparse].astype(np.int64) * self.ncol + col[sparse]
            q = np.minimum(np.searchsorted(ks, target), len(ks) - 1)
            found = ks[q] == target
            ok[sparse] = found
            out[sparse] = np.where(found, self.order[q], self.missing)
        return out, ok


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
    O(P k^2) at worst (at most k merging rounds of O(P k)); the work is done by
    :func:`_restack_t` in the (k, P) layout.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    P, k = lo.shape
    if k < 2 or P == 0:
        return lo.copy(), hi.copy()
    jt = None if joined is None else np.asarray(joined, bool).T.copy()
    lo_t, hi_t = _restack_t(lo.T.copy(), hi.T.copy(), jt)  # copies: _restack_t works in place
    return np.ascontiguousarray(lo_t.T), np.ascontiguousarray(hi_t.T)


def _restack_t(lo: np.ndarray, hi: np.ndarray, joined: np.ndarray | None):
    """:func:`restack_in_order` in the transposed layout: ``lo``, ``hi`` (k, P), ``joined`` (k - 1, P).

    Overwrites and returns ``lo`` and ``hi``.  Each round merges the overlapping neighbours
    into the blocks and re-stacks the blocks (:func:`_restack_round`).  A round changes only
    the points whose blocks changed: those with an overlap, and in the first round those with
    a joined pair; the others keep their values (a round's result depends only on the
    blocks), so each round works on those points alone.
    """
    k, P = lo.shape
    if k < 2 or P == 0:
        return lo, hi
    sep = np.ones((k - 1, P), bool) if joined is None else ~joined
    # the members' lengths, first moments and mid-points, stacked: one scan for the three sums
    q = np.empty((k, 3, P))
    np.subtract(hi, lo, out=q[:, 0])
    q[:, 1] = 0.5 * (hi * hi - lo * lo)
    q[:, 2] = 0.5 * (hi + lo)
    cs = np.cumsum(q[:, 0], axis=0)
    cs_ex = np.empty_like(cs)
    cs_ex[0] = 0.0
    cs_ex[1:] = cs[:-1]
    act = None  # the points of the round (None: all)
    for r in range(k):
        if act is None:
            l, h = lo, hi
        else:
            l, h = lo[:, act], hi[:, act]
        viol = h[:-1] > l[1:] + Z_TOL
        need = viol.any(axis=0)
        if r == 0 and joined is not None:  # joined blocks are re-stacked at least once
            need |= ~sep.all(axis=0)
        if not need.all():
            c = np.flatnonzero(need)
            if len(c) == 0:
                break
            act = c if act is None else act[c]
            l, h, viol = l[:, c], h[:, c], viol[:, c]
        if act is None:
            sep &= ~viol
            _restack_round(lo, hi, q, cs, cs_ex, sep)
        else:
            sp = sep[:, act] & ~viol
            sep[:, act] = sp
            _restack_round(l, h, q[:, :, act], cs[:, act], cs_ex[:, act], sp)
            lo[:, act], hi[:, act] = l, h
    return lo, hi


def _restack_round(lo, hi, q, cs, cs_ex, sep):
    """One round of :func:`_restack_t` on (k, P) arrays, in place: re-stack the blocks of ``sep``.

    A block is a run of positions not separated by ``sep``.  Forward scans along the k
    positions, restarted at every separation, give at each block's last member its sums
    (length, first moment, mid-points: ``q``), size and least offset ``cs_ex``; the block's
    base is computed there and carried back over the block.  The sums add in the same order
    as a ``bincount`` over the block ids (from 0.0, member by member, bottom to top), and the
    base uses the same operations, so the result has the same bits.
    """
    k, P = lo.shape
    tot = np.empty((3, P))
    n = np.empty((k, P), np.dtype(np.int16) if k < 2**15 else np.dtype(np.int64))
    off = np.empty((k, P))
    base = np.empty((k, P))

    def block_base(a):  # base of the block ending at position a, from its totals
        L, M1, Sm = tot
        mm = Sm / n[a]
        centre = np.where(L > 0, M1 / np.where(L > 0, L, 1.0), mm)
        np.subtract(centre, 0.5 * L, out=base[a])

    tot[:] = 0.0
    tot += q[0]
    n[0] = 1
    off[0] = cs_ex[0]
    for a in range(1, k):
        s = sep[a - 1]
        block_base(a - 1)  # (used only where a block ends at a - 1)
        np.copyto(tot, 0.0, where=s)  # a block starts from 0.0, as bincount's sums do
        tot += q[a]
        np.add(n[a - 1], 1, out=n[a])
        n[a][s] = 1
        np.minimum(off[a - 1], cs_ex[a], out=off[a])
        np.copyto(off[a], cs_ex[a], where=s)
    block_base(k - 1)
    # backward: each member takes its block's values (those of the block's last member)
    for a in range(k - 2, -1, -1):
        s = ~sep[a]
        np.copyto(base[a], base[a + 1], where=s)
        np.copyto(n[a], n[a + 1], where=s)
        np.copyto(off[a], off[a + 1], where=s)
    multi = n > 1
    np.copyto(lo, base + (cs_ex - off), where=multi)
    np.copyto(hi, base + (cs - off), where=multi)


def _stable_sort_stack(I: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Sort the k records of each column of (k, P) ``I``, ``lo``, ``hi`` by ``lo + 1e-6 hi``, stably.

    Returns the sorted copies: the same order as ``argsort(..., axis=0, kind="stable")``
    (records of equal key keep their order).  For small k each record's rank is counted from
    the k (k - 1) / 2 pairwise comparisons (a later record goes first only if strictly lower)
    and the columns are permuted by one scatter and takes, without a per-column sort; this runs
    in chunks of :data:`_SORT_BLOCK` entries, whose tables stay in cache.
    """
    k, P = lo.shape
    zk = np.multiply(hi, 1e-6)
    zk += lo
    if k > _RANK_K or np.isnan(zk).any():  # a general sort (NaNs last, as argsort puts them)
        pos = np.argsort(zk, axis=0, kind="stable")
        pos *= P
        pos += np.arange(P)
        return I.take(pos), lo.take(pos), hi.take(pos)
    out = [np.empty_like(I), np.empty_like(lo), np.empty_like(hi)]
    step = max(1, _SORT_BLOCK // k)
    flat = np.arange(k, dtype=np.intp)[:, None] * P  # flat index of row a, column 0
    rank = np.empty((k, min(step, P)), np.int8)
    for c0 in range(0, P, step):
        c1 = min(c0 + step, P)
        m = c1 - c0
        z = zk[:, c0:c1]
        # rank of record a: a, plus the later records strictly below it, minus the earlier ones above
        rk = rank[:, :m]
        rk[:] = np.arange(k, dtype=np.int8)[:, None]
        for a in range(k - 1):
            for b in range(a + 1, k):
                lt = np.less(z[b], z[a]).view(np.int8)
                rk[a] += lt
                rk[b] -= lt
        pos = rk.astype(np.intp)
        pos *= m
        pos += np.arange(m)  # position of each record in the sorted chunk
        src = np.empty((k, m), np.intp)  # the inverse: which record (flat index) goes there
        src.reshape(-1)[pos.reshape(-1)] = (flat + np.arange(c0, c1)).reshape(-1)
        for X, Y in zip((I, lo, hi), out):
            Y[:, c0:c1] = X.take(src)
    return out


def _recorrect(I, zlo, zhi, lo_new, hi_new):
    """Check and re-correct the points of (k, P) record indices ``I`` (any order in a column).

    Returns (points re-stacked, points restored, change in the number of records that differ
    from their pre-smoothing interval).  Writes the re-corrected intervals into ``lo_new``,
    ``hi_new``.
    """
    I, LO, HI = _stable_sort_stack(I, zlo.take(I, mode="clip"), zhi.take(I, mode="clip"))
    NL = lo_new.take(I, mode="clip")
    NH = hi_new.take(I, mode="clip")
    # contacts before smoothing (touching within CONTACT_TOL, zero-length records included)
    joined = np.abs(LO[1:] - HI[:-1]) <= CONTACT_TOL
    bad = (NH[:-1] > NL[1:] + Z_TOL).any(axis=0)
    bad |= (joined & (NL[1:] != NH[:-1])).any(axis=0)
    if not bad.any():
        return 0, 0, 0
    c = np.flatnonzero(bad)
    Ib, jb, LO, HI, NL, NH = I[:, c], joined[:, c], LO[:, c], HI[:, c], NL[:, c], NH[:, c]
    before = int(np.count_nonzero((NL != LO) | (NH != HI)))
    lo_b, hi_b = _restack_t(NL, NH, jb)
    still = (hi_b[:-1] > lo_b[1:] + Z_TOL).any(axis=0)
    still |= (jb & (lo_b[1:] != hi_b[:-1])).any(axis=0)
    if still.any():
        lo_b[:, still], hi_b[:, still] = LO[:, still], HI[:, still]
    lo_new[Ib], hi_new[Ib] = lo_b, hi_b
    after = int(np.count_nonzero((lo_b != LO) | (hi_b != HI)))
    nstill = int(still.sum())
    return len(c) - nstill, nstill, after - before


def _moving_box(res: np.ndarray, nb, cnt: np.ndarray, recursions: int):
    """The moving box's recursions on ``res`` (length R + 1; slot R is what a missing neighbour reads).

    Each pass is ``(d + sum_k w_k d[neighbour_k]) / count``, block by block (the gathered
    neighbours stay in cache).  A missing neighbour has index R and weight 0: slot R holds
    ``d[0] * 0.0``, which is what the gather of record 0 times the weight 0 gives, so the
    grid-aligned case (boolean weights) reads it directly with no multiplication.  The passes
    alternate between ``res`` and one more buffer, so ``res`` is overwritten.

    Returns
    -------
    d, spare : ndarray (R + 1,)
        The smoothed fluctuation and the other buffer (free).
    """
    R = len(res) - 1
    bufs = (np.empty(R + 1), res)
    tmp = np.empty(min(_BLOCK, R))
    d = res
    d[R] = d[0] * 0.0
    for it in range(recursions):
        acc = bufs[it % 2]
        for a in range(0, R, _BLOCK):
            b = min(a + _BLOCK, R)
            t = tmp[: b - a]
            ac = acc[a:b]
            first = True
            for i0, i1, w0, w1, _g in nb:  # weights are 0 where the neighbour is missing
                np.take(d, i0[a:b], out=t, mode="clip")
                if i1 is not None:
                    t *= w0[a:b]
                if first:  # d + t, as a copy of d plus t
                    np.add(d[a:b], t, out=ac)
                    first = False
                else:
                    ac += t
                if i1 is not None:
                    np.take(d, i1[a:b], out=t, mode="clip")
                    t *= w1[a:b]
                    ac += t
            ac /= cnt[a:b]
        acc[R] = acc[0] * 0.0
        d = acc
    return d, bufs[recursions % 2]


def _pair_sums(x: np.ndarray, y: np.ndarray, s: complex, buf: np.ndarray) -> complex:
    """``s.real + x[0] + x[1] + ...`` and ``s.imag + y[0] + ...``, each added one by one, in order.

    The order of a ``bincount`` over the weights.  The two chains run as the real and imaginary
    parts of one complex accumulation (componentwise IEEE additions, so the same bits as two
    real ones, at about the latency of one).
    """
    w = buf[: len(x)]
    w.real = x
    w.imag = y
    w[0] += s
    return complex(np.add.accumulate(w, out=w)[-1])


def _conserve_rmsd(rec: Records, d, spare, sys_z, lab, nt):
    """New intervals ``(lo, hi)`` in the buffers ``spare`` and ``d``: the modified moving box's rescaling.

    ``d`` is the smoothed fluctuation; the unsmoothed one, ``mid - sys_z``, is recomputed from
    the records.  Per label (tow) t: ``d = m1 + (d - m1) * sqrt(v0 / v1)`` (m0, v0 and m1, v1 the
    mean and variance of the unsmoothed and smoothed fluctuation over the tow), then
    ``mid = sys_z + d`` and the interval keeps its length.  The sums run over the runs of records
    of one label (records are grouped by section, so an open specimen's tow is one run), each
    run added in order to its label's sum: the operands and order of a ``bincount`` over the
    records, so the same bits.  All temporaries are per run.

    Returns
    -------
    lo, hi : ndarray (R,)
        Views of ``spare`` and ``d``.
    changed : int
        Records whose interval differs from the pre-smoothing one.
    """
    R = len(rec.zlo)
    d, lo_all = d[:R], spare[:R]
    cs = rec.sec_count
    nz = cs > 0
    ls, ss = lab[nz], rec.sec_start[nz]
    brk = np.flatnonzero(np.r_[True, ls[1:] != ls[:-1]])
    run_a = ss[brk].tolist()
    runs = list(zip(ls[brk].tolist(), run_a, run_a[1:] + [R]))
    n = np.bincount(lab, weights=cs, minlength=nt)  # records per label (exact: whole numbers)
    nn = np.maximum(n, 1.0)
    L = max((b - a for _, a, b in runs), default=0)
    res = np.empty(L)
    buf = np.empty(L, complex)

    def fluctuation(a, b):  # mid - sys_z, as it was before smoothing
        r = res[: b - a]
        np.add(rec.zlo[a:b], rec.zhi[a:b], out=r)
        r *= 0.5
        r -= sys_z[a:b]
        return r

    S = np.zeros(nt, complex)  # sum of the unsmoothed (real) and smoothed (imag) fluctuation
    for t, a, b in runs:
        S[t] = _pair_sums(fluctuation(a, b), d[a:b], S[t], buf)
    m0, m1 = S.real / nn, S.imag / nn
    V = np.zeros(nt, complex)  # sums of squared deviations from m0 and m1
    for t, a, b in runs:
        r = fluctuation(a, b)
        r -= m0[t]
        r *= r
        q = lo_all[a:b]  # scratch until the interval is written
        np.subtract(d[a:b], m1[t], out=q)
        q *= q
        V[t] = _pair_sums(r, q, V[t], buf)
    v0, v1 = V.real / nn, V.imag / nn
    scale = np.where(v1 > 0, np.sqrt(v0 / np.where(v1 > 0, v1, 1.0)), 1.0)
    changed = 0
    for t, a, b in runs:  # d = m1 + (d - m1) * scale; new_mid = sys_z + d; lo, hi = mid -+ half
        dd = d[a:b]
        dd -= m1[t]
        dd *= scale[t]
        dd += m1[t]
        dd += sys_z[a:b]
        half = res[: b - a]
        np.subtract(rec.zhi[a:b], rec.zlo[a:b], out=half)
        half *= 0.5
        lo = np.subtract(dd, half, out=lo_all[a:b])
        hi = np.add(dd, half, out=dd)
        changed += int(np.count_nonzero((lo != rec.zlo[a:b]) | (hi != rec.zhi[a:b])))
    return lo_all, d, changed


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

    Notes
    -----
    Time O(records * recursions); memory four float arrays of R + 1 entries besides the
    neighbour tables (int32), all other temporaries per block (:data:`_BLOCK` entries) or per
    tow.  The checks take each class of points with k records in blocks of (k, P) gathers.
    """
    info = {"smoothing_points_restored": 0, "smoothing_points_recorrected": 0, "smoothing_records_changed": 0}
    R = len(rec.zlo)
    if R == 0 or recursions <= 0:
        return info
    # the fluctuation mid - sys_z, with a spare slot R (what a missing neighbour reads)
    res = np.empty(R + 1)
    np.add(rec.zlo, rec.zhi, out=res[:R])
    res[:R] *= 0.5  # mid
    res[:R] -= sys_z
    nb = fibre_neighbours(rec, topology, grid, torus=torus, missing=R)
    cnt = np.ones(R, np.uint8)  # 1 + neighbours present (1-3): exact, and cast to float on division
    for *_, g in nb:
        cnt += g
    d, spare = _moving_box(res, nb, cnt, recursions)
    del nb, cnt, res
    # modified moving box: per tow, rescale the fluctuation so that its RMSD is conserved
    if torus is None:
        nt, lab = topology.n_tows, rec.sec_tow
    else:  # one group per torus tow: its records over the box are one period of it
        nt, lab = torus.n_tows, torus.tow
    lo_new, hi_new, changed = _conserve_rmsd(rec, d, spare, sys_z, np.asarray(lab, np.intp), nt)
    del d, spare
    # validity: the pre-smoothing stacking order must still hold at every point; where it does not,
    # re-correct: re-stack the offending runs contiguously in that order (lengths and centre of
    # mass of each run kept); restore the point only if that fails
    if groups is None:
        if key is None:
            raise TypeError("the grid point key is needed when the grouping is not given")
        groups = group_points(key)
    order, starts, sizes = groups
    restored = recorrected = 0
    if len(sizes):
        count = np.bincount(sizes)  # the group sizes present, without sorting the sizes
        for kk in np.flatnonzero(count[2:]) + 2:
            k = int(kk)
            st = starts[sizes == k]
            ar = np.arange(k, dtype=st.dtype)[:, None]
            step = max(1, _CHECK_BLOCK // k)
            for a in range(0, len(st), step):
                I = order.take(st[a : a + step] + ar, mode="clip")  # (k, P): one column per point
                nr, ns, dc = _recorrect(I, rec.zlo, rec.zhi, lo_new, hi_new)
                recorrected += nr
                restored += ns
                changed += dc
    info["smoothing_points_recorrected"] = recorrected
    info["smoothing_points_restored"] = restored
    info["smoothing_records_changed"] = changed
    rec.zlo, rec.zhi = lo_new, hi_new
    return info
