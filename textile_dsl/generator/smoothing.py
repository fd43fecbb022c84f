"""Step 5: smoothing of the z-ordering corrections along the fibre direction (Section 3.4(c)).

The z-ordering moves intervals rigidly at single grid points, which leaves steps in a
tow's surfaces where a correction starts or ends.  We smooth the *correction*
``delta = mid_after - mid_before`` of each tow's mid-surface with the moving box
(±1, four recursions) along the tow's nominal fibre direction only — never across it,
so transverse irregularities (fibre-fibre shear, Fig. 2(c)) stay.  The along-fibre
neighbour of record (row r, column c) on row r±1 is at column ``c ± drift`` (drift = the
nominal centreline's shift in columns per row: 0 for a tow along a grid axis,
fractional for a bias tow, linearly interpolated).  Interval lengths are kept, so
section areas are exactly unchanged, and where no correction was made delta is 0 and
the surface is untouched.

Constraint (no new interpenetration): at every multiply occupied grid point the
pre-smoothing stacking (intervals sorted by z, non-overlapping after z-ordering) must
still be non-overlapping in the same order after smoothing; at points where it is not,
all records of the point are restored to their pre-smoothing values.  Since every
pairwise Eq. (6) state at a point is then preserved (up to gaps becoming contacts or
contacts opening), no ordering, interpenetration or overhang condition can be created.

Notes
-----
O(records * recursions) gathers, vectorised; a dense (tows x rows) table of section ids.
"""

from __future__ import annotations

import numpy as np

from .discretize import Records
from .zorder import group_points, size_classes

__all__ = ["smooth_corrections", "fibre_neighbours", "TOL"]

TOL = 1e-12


def fibre_neighbours(rec: Records, topology, grid, which: np.ndarray | None = None):
    """Along-fibre neighbours of records ``which`` (default all) on rows r-1 and r+1.

    Returns, for k = -1, +1, (i0, i1, w0, w1, ok): the two records bracketing the
    neighbour position (linear interpolation weights w0, w1) and whether it exists.
    """
    nt = topology.n_tows
    nrows = max(grid.nx, grid.ny)
    table = np.full((nt, nrows), -1, dtype=np.int64)
    table[rec.sec_tow, rec.sec_row] = np.arange(len(rec.sec_count))
    start = rec.sec_start
    rs = rec.rec_sec
    if which is not None:
        rs = rs[which]
    t = rec.sec_tow[rs]
    r = rec.sec_row[rs].astype(np.int64)
    ax = rec.sec_axis
    c = (np.where(ax[rs] == 0, rec.j[which], rec.i[which]) if which is not None
         else rec.col(rs)).astype(np.int64)
    n = np.asarray(topology.tow_normal, dtype=float)
    # columns per row of the nominal centreline
    dr = np.where(ax == 0, grid.dx, grid.dy)
    dc = rec._dc
    nm = np.where(ax == 0, n[rec.sec_tow, 0], n[rec.sec_tow, 1])
    ncr = np.where(ax == 0, n[rec.sec_tow, 1], n[rec.sec_tow, 0])
    drift_s = -nm / ncr * dr / dc
    drift = drift_s[rs]
    oblique = bool(np.any(drift_s != 0))
    nrow_tow = np.where(ax == 0, grid.nx, grid.ny)[rs]
    out = []
    for k in (-1, 1):
        rr = r + k
        okr = (rr >= 0) & (rr < nrow_tow)
        s2 = np.where(okr, table[t, np.clip(rr, 0, nrows - 1)], -1)
        s2c = np.maximum(s2, 0)
        c0 = rec.sec_col0[s2c]
        cnt = rec.sec_count[s2c]
        st = start[s2c]
        if not oblique:
            inside = (s2 >= 0) & (c >= c0) & (c < c0 + cnt)
            i0 = np.where(inside, st + c - c0, 0)
            w = inside.astype(float)
            out.append((i0, i0, w, np.zeros_like(w), inside))
            continue
        cf = c + k * drift
        f0 = np.floor(cf).astype(np.int64)
        fr = cf - f0
        idx = []
        for cc in (f0, f0 + 1):
            inside = (s2 >= 0) & (cc >= c0) & (cc < c0 + cnt)
            idx.append(np.where(inside, st + cc - c0, -1))
        w0 = np.where(idx[0] >= 0, 1.0 - fr, 0.0)
        w1 = np.where(idx[1] >= 0, fr, 0.0)
        tot = w0 + w1
        # renormalise when only one of the two interpolation points exists
        good = tot > 1e-12
        w0 = np.where(good, w0 / np.where(good, tot, 1.0), 0.0)
        w1 = np.where(good, w1 / np.where(good, tot, 1.0), 0.0)
        out.append((np.maximum(idx[0], 0), np.maximum(idx[1], 0), w0, w1, good))
    return out


def _active_records(rec: Records, delta: np.ndarray, topology, grid, reach: int):
    """Records of sections within ``reach`` rows (same tow) of a section with a nonzero delta."""
    nzs = rec.sec_count > 0
    S = len(rec.sec_count)
    has = np.zeros(S, bool)
    if len(delta):
        has[nzs] = np.add.reduceat((delta != 0).astype(np.int64), rec.sec_start[nzs]) > 0
    nrows = max(grid.nx, grid.ny)
    flag = np.zeros((topology.n_tows, nrows + 2 * reach), bool)
    flag[rec.sec_tow[has], rec.sec_row[has] + reach] = True
    grown = flag.copy()
    for k in range(1, reach + 1):
        grown[:, k:] |= flag[:, :-k]
        grown[:, :-k] |= flag[:, k:]
    act_sec = grown[rec.sec_tow, rec.sec_row + reach]
    return np.flatnonzero(np.repeat(act_sec, rec.sec_count))


def smooth_corrections(rec: Records, mid_before: np.ndarray, key: np.ndarray, topology, grid,
                       recursions: int = 4, groups=None):
    """Smooth the z-ordering corrections of ``rec`` (in place) and restore invalid points.

    Parameters
    ----------
    groups : (order, starts, sizes), optional
        Records grouped by grid point (:func:`~.zorder.group_points` of ``key``).

    Returns
    -------
    dict
        ``smoothing_points_restored``: grid points put back to their unsmoothed state.
    """
    mid = 0.5 * (rec.zlo + rec.zhi)
    half = 0.5 * (rec.zhi - rec.zlo)
    delta = mid - mid_before
    info = {"smoothing_points_restored": 0, "smoothing_records_changed": 0}
    if not np.any(delta != 0):
        return info
    act = _active_records(rec, delta, topology, grid, recursions)
    nb = fibre_neighbours(rec, topology, grid, act)
    cnt = 1.0 + sum(g.astype(float) for *_, g in nb)
    d = delta.copy()
    for _ in range(recursions):
        acc = d[act]
        for i0, i1, w0, w1, g in nb:
            acc = acc + np.where(g, w0 * d[i0] + w1 * d[i1], 0.0)
        d[act] = acc / cnt
    new_mid = mid_before + d
    lo_new, hi_new = new_mid - half, new_mid + half
    # validity: the pre-smoothing stacking order must still hold at every point
    order, starts, sizes = group_points(key) if groups is None else groups
    restored = 0
    for k, I in size_classes(order, starts, sizes, rec.zlo + 1e-6 * rec.zhi):
        bad = np.any(hi_new[I[:, :-1]] > lo_new[I[:, 1:]] + TOL, axis=1)
        if bad.any():
            sel = I[bad].ravel()
            lo_new[sel] = rec.zlo[sel]
            hi_new[sel] = rec.zhi[sel]
            restored += int(bad.sum())
    info["smoothing_points_restored"] = restored
    info["smoothing_records_changed"] = int(np.count_nonzero((lo_new != rec.zlo) | (hi_new != rec.zhi)))
    rec.zlo, rec.zhi = lo_new, hi_new
    return info
