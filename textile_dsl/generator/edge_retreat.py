"""Step 3: rho-ordering by edge retreat (Section 3.3(b), Figs. 6-7) with area-conserving dilation (3.4(a)).

For every pair of same-genus tows (m left of n per O^(rho)) and every marching row on
which their sections share grid points, the Eq. (6) states of the shared points are
collected into a bit mask (1: m above n, 2: m below n, 4: overlap).  Points where either
tow has a zero-length interval (an abutment facet, no material) are ignored.  A row is
retreated when

(i)  some shared point overlaps (mask & 4), or
(ii) the row's states differ from those of the same pair on row r-1 or r+1 (both rows
     sharing points), i.e. unless both masks are the same single state.

Retreat: the new common point is ``c* = ceil((j_>^(m) + j_<^(n)) / 2)``; m keeps columns
<= c*, n keeps columns >= c*.  c* is the tow abutment: both tows keep the point with a
zero-length interval at their own mid-surface (the vertical facet of Fig. 7(b) has no
thickness on a point grid, which keeps the zero-interpenetration invariant strict), and
the pair is tagged there.  Each retreated section is then dilated in z about its
mid-surface by a factor ``1 + c w`` that decreases linearly from the retreated edge
(w = 1) to the far edge (w = 0) (both edges retreated: uniform), with c chosen so that
the section's area returns to its target (Fig. 7(c)).  The pass is repeated until no
row qualifies (dilation can create new overlaps on other rows' neighbours), at most
``MAX_PASSES`` times; rows still qualifying then are counted (``edge_retreat_unconverged``).

Notes
-----
Vectorised over sections: candidate pairs by sorting sections by (genus, row, first
column); cost O(S log S + shared points) per pass, S = number of sections.  The dilation
reads only the records of the retreated sections (gathered); the other records are
re-centred (``mid -+ t/2``, their dilation factor being exactly 1) in one pass over
blocks of records written straight into the new records.
"""

from __future__ import annotations

import numpy as np

from textile_dsl._util import segment_ids, segment_offsets
from textile_dsl.generator.discretize import Records
from textile_dsl.geometry import Z_TOL

__all__ = ["edge_retreat", "pair_states", "same_genus_pairs", "MAX_PASSES"]

#: passes of edge retreat before the rows still qualifying are left to the z-ordering
MAX_PASSES = 12

#: records per block of the per-record arithmetic (bounds its temporaries)
_BLOCK = 1 << 18


def _retreat_records(rec, rs, ridx, new0, new1, cutL, cutR, changed, both, span, unwrapped=False):
    """For records ``ridx`` (of sections ``rs``): kept, mid-point, thickness, dilation weight.

    ``unwrapped``: columns from the section offsets (a periodic specimen's sections keep columns
    in their own frame while the records' grid indices wrap around), not from the records.
    """
    if unwrapped:
        col = rec.sec_col0[rs] + (ridx - rec.sec_start[rs])
    else:
        col = np.where(rec.sec_axis[rs] == 0, rec.j[ridx], rec.i[ridx])
    n0, n1 = new0[rs], new1[rs]
    keep = (col >= n0) & (col <= n1)
    zlo, zhi = rec.zlo[ridx], rec.zhi[ridx]
    mid = 0.5 * (zlo + zhi)
    t = zhi - zlo
    # zero-length intervals at the abutment points
    cl = cutL[rs]
    facet = (cl & (col == n0)) | (cutR[rs] & (col == n1))
    t = np.where(facet, 0.0, t)
    # dilation weights
    sp = span[rs]
    w = np.where(
        both[rs],
        1.0,
        np.where(
            cl,
            (n1 - col) / np.where(sp > 0, sp, 1.0),
            (col - n0) / np.where(sp > 0, sp, 1.0),
        ),
    )
    w = np.where(sp > 0, w, 1.0)
    w = np.where(changed[rs] & keep, w, 0.0)
    return keep, mid, t, w


def same_genus_pairs(rec: Records, genus: np.ndarray, Orho: np.ndarray):
    """Pairs of sections (left, right) of same-genus tows on the same row that share columns."""
    cnt = rec.sec_count
    ne = np.flatnonzero(cnt > 0)
    g = genus[rec.sec_tow[ne]]
    c0 = rec.sec_col0[ne]
    order = ne[np.lexsort((c0, rec.sec_row[ne], g))]
    gs = genus[rec.sec_tow[order]]
    rs = rec.sec_row[order]
    c0s = rec.sec_col0[order]
    c1s = c0s + rec.sec_count[order] - 1
    A, B = [], []
    for k in range(1, len(order)):
        hit = (gs[:-k] == gs[k:]) & (rs[:-k] == rs[k:]) & (c0s[k:] <= c1s[:-k])
        if not hit.any():
            break
        idx = np.flatnonzero(hit)
        A.append(order[idx])
        B.append(order[idx + k])
    if not A:
        e = np.zeros(0, np.int64)
        return e, e
    a, b = np.concatenate(A), np.concatenate(B)
    o = Orho[rec.sec_tow[a], rec.sec_tow[b]]
    keep = o != 0
    a, b, o = a[keep], b[keep], o[keep]
    left = np.where(o < 0, a, b)  # O^(rho)[m, n] = -1: m left of (lower rho than) n
    right = np.where(o < 0, b, a)
    return left, right


def pair_states(rec: Records, left: np.ndarray, right: np.ndarray, start: np.ndarray, shift=None):
    """Per pair: bit mask of Eq. (6) states over shared points with material; shared column range.

    ``shift`` (periodic specimens): per pair, the columns to add to the right section's to put it
    in the left one's frame (a pair across a side face); the range is in the left one's frame.
    """
    c0L, c0R = rec.sec_col0[left], rec.sec_col0[right]
    if shift is not None:
        c0R = c0R + shift
    c1L, c1R = c0L + rec.sec_count[left] - 1, c0R + rec.sec_count[right] - 1
    lo = np.maximum(c0L, c0R)
    hi = np.minimum(c1L, c1R)
    n = np.maximum(hi - lo + 1, 0)
    P = len(left)
    tot = int(n.sum())
    if tot == 0:
        return np.zeros(P, np.int64), lo, hi
    ps = segment_ids(n)
    off = np.zeros(P, np.int64)
    np.cumsum(n[:-1], out=off[1:])
    col = lo[ps] + segment_offsets(n)
    iL = start[left][ps] + col - c0L[ps]
    iR = start[right][ps] + col - c0R[ps]
    zl_lo, zl_hi = rec.zlo[iL], rec.zhi[iL]
    zr_lo, zr_hi = rec.zlo[iR], rec.zhi[iR]
    st = np.where(zl_lo >= zr_hi - Z_TOL, 1, np.where(zl_hi <= zr_lo + Z_TOL, 2, 4))
    mat = ((zl_hi - zl_lo) > Z_TOL) & ((zr_hi - zr_lo) > Z_TOL)
    st = np.where(mat, st, 0)
    mask = np.zeros(P, np.int64)
    nz = n > 0
    mask[nz] = np.bitwise_or.reduceat(st, off[nz])
    return mask, lo, hi


def _flag_rows(rec: Records, left, right, mask, wrap=None):
    """Rows to retreat: condition (i) or (ii); ``wrap(left, right)`` gives more adjacent pairs."""
    tl, tr, row = rec.sec_tow[left], rec.sec_tow[right], rec.sec_row[left]
    o = np.lexsort((row, tr, tl))
    flag = (mask & 4) != 0
    if len(o) > 1:
        a, b = o[:-1], o[1:]
        adj = (tl[a] == tl[b]) & (tr[a] == tr[b]) & (row[b] == row[a] + 1)
        ma, mb = mask[a], mask[b]
        single = (ma == mb) & ((ma == 1) | (ma == 2))
        differ = adj & (ma != 0) & (mb != 0) & ~single
        flag[a[differ]] = True
        flag[b[differ]] = True
    if wrap is not None:  # periodic: the same pair on the next row of the torus (also past a face)
        a, b = wrap(left, right)
        ma, mb = mask[a], mask[b]
        single = (ma == mb) & ((ma == 1) | (ma == 2))
        differ = (ma != 0) & (mb != 0) & ~single
        flag[a[differ]] = True
        flag[b[differ]] = True
    return flag


def _pairs(rec, genus, Orho, wrap):
    """Candidate pairs and, with ``wrap``, those across a side face with their column shifts."""
    if wrap is None:
        left, right = same_genus_pairs(rec, genus, Orho)
        return left, right, None
    return wrap.side_pairs(rec)


def edge_retreat(rec: Records, genus: np.ndarray, Orho: np.ndarray, wrap=None):
    """Apply edge retreat until no row qualifies.

    ``wrap``, for a periodic-deviation specimen (:class:`~.torus.TorusWrap`): the sections keep
    columns in their own frame, their records wrap around the grid; ``wrap.side_pairs(rec)``
    gives the same-genus pairs that share points on the torus (in place of
    :func:`same_genus_pairs`), with the column shift between their frames (non-zero across a
    side face), and ``wrap(left, right) -> (a, b)`` the pairs (indices into
    ``left``/``right``) that are the same two tows on successive rows of the torus, so that
    condition (ii) also compares the rows on either side of a marching face; ``wrap.ncol`` is
    the number of columns of each section's grid line.  None (default): the faces are ends.

    Returns
    -------
    Records, ndarray (K, 4), dict
        The corrected records, abutment rows (tow_a, tow_b, i, j) and counters.
    """
    abut = []
    info = {
        "edge_retreat_rows": 0,
        "edge_retreat_passes": 0,
        "edge_retreat_area_unrestored": 0,
        "edge_retreat_conflicts": 0,
        "edge_retreat_unconverged": 0,
    }
    for _ in range(MAX_PASSES + 1):
        if info["edge_retreat_passes"] == MAX_PASSES:
            # out of passes: count the rows that would still qualify (left to the z-ordering)
            left, right, shift = _pairs(rec, genus, Orho, wrap)
            if len(left):
                mask, _, _ = pair_states(rec, left, right, rec.sec_start, shift)
                info["edge_retreat_unconverged"] = int(_flag_rows(rec, left, right, mask, wrap).sum())
            break
        start = rec.sec_start
        left, right, shift = _pairs(rec, genus, Orho, wrap)
        if len(left) == 0:
            break
        mask, lo, hi = pair_states(rec, left, right, start, shift)
        flag = _flag_rows(rec, left, right, mask, wrap)
        if not flag.any():
            break
        info["edge_retreat_passes"] += 1
        info["edge_retreat_rows"] += int(flag.sum())
        L, Rr = left[flag], right[flag]
        c1L = rec.sec_col0[L] + rec.sec_count[L] - 1
        c0R = rec.sec_col0[Rr]
        shR = None if shift is None else shift[flag]
        if shR is not None:  # a pair across a side face: c* in the left section's frame
            c0R = c0R + shR
        cstar = (c1L + c0R + 1) // 2  # mean of the old limits, rounded up
        S = len(rec.sec_count)
        col0 = rec.sec_col0.copy()
        col1 = rec.sec_col0 + rec.sec_count - 1
        new1 = col1.copy()
        new0 = col0.copy()
        np.minimum.at(new1, L, cstar)
        np.maximum.at(new0, Rr, cstar if shR is None else cstar - shR)
        cutR = np.zeros(S, bool)  # right edge retreated (section is the left tow of a retreated pair)
        cutL = np.zeros(S, bool)
        cutR[L] = True
        cutL[Rr] = True
        bad = (new0 > new1) & (rec.sec_count > 0)  # empty sections (tow outside the row) stay empty
        if bad.any():
            info["edge_retreat_conflicts"] += int(bad.sum())
            # a section squeezed to nothing (e.g. one lying inside its neighbour's range, c* left of
            # all of it) keeps the one point of its own extent nearest the middle of the conflict
            m = np.clip((new0[bad] + new1[bad]) // 2, col0[bad], col1[bad])
            new0[bad] = m
            new1[bad] = m
        changed = cutR | cutL
        # abutment tags (tow of L, tow of R, i, j) at c*
        ax = rec.sec_axis[L]
        rowL = rec.sec_row[L]
        cab = cstar if wrap is None else cstar % wrap.ncol[L]  # the abutment's grid column
        abut.append(
            np.stack(
                [
                    rec.sec_tow[L],
                    rec.sec_tow[Rr],
                    np.where(ax == 0, rowL, cab),
                    np.where(ax == 0, cab, rowL),
                ],
                axis=1,
            )
        )
        span = np.maximum(new1 - new0, 0).astype(float)
        both = cutL & cutR
        start_all = rec.sec_start
        # the records of the retreated sections, gathered (a few per cent of all records): their
        # kept thickness and its dilation weight summed per section (segments of whole sections,
        # so the same sums as over all records), then their dilated intervals
        cs = np.flatnonzero(changed & (rec.sec_count > 0))
        cnt = rec.sec_count[cs]
        rs = np.repeat(cs, cnt)
        ridx = segment_offsets(cnt) + np.repeat(start_all[cs], cnt)
        keep, mid, t, w = _retreat_records(
            rec, rs, ridx, new0, new1, cutL, cutR, changed, both, span, wrap is not None
        )
        sum_t = np.zeros(S)
        sum_tw = np.zeros(S)
        if len(ridx):
            loc = np.zeros(len(cs), np.int64)
            np.cumsum(cnt[:-1], out=loc[1:])
            tk = np.where(keep, t, 0.0)
            sum_t[cs] = np.add.reduceat(tk, loc)
            sum_tw[cs] = np.add.reduceat(tk * w, loc)
            del tk
        target = rec.sec_area / (rec.sec_dc * rec.sec_nperp)
        cfac = np.zeros(S)
        okd = changed & (sum_tw > 0)
        cfac[okd] = (target[okd] - sum_t[okd]) / sum_tw[okd]
        info["edge_retreat_area_unrestored"] += int(np.count_nonzero(changed & ~(sum_tw > 0)))
        t_new = t * (1.0 + cfac[rs] * w)
        c_lo, c_hi = mid - 0.5 * t_new, mid + 0.5 * t_new
        del mid, t, w, t_new, rs
        R = len(rec.tow)
        n_keep = R - int(np.count_nonzero(~keep))
        # every record: the interval re-centred on its mid-point (for a section not retreated the
        # factor is exactly 1: t * (1 + 0 * 0) = t), the retreated sections' records patched in,
        # the dropped ones left out; written straight into the new records, in blocks
        out = Records(
            np.empty(n_keep, rec.tow.dtype),
            np.empty(n_keep, rec.i.dtype),
            np.empty(n_keep, rec.j.dtype),
            np.empty(n_keep),
            np.empty(n_keep),
            rec.sec_tow,
            rec.sec_row,
            rec.sec_axis,
            new0,
            new1 - new0 + 1,
            rec.sec_nperp,
            rec.sec_area,
            rec.sec_dc,
        )
        o0 = 0
        for r0 in range(0, R, _BLOCK):
            r1 = min(r0 + _BLOCK, R)
            zl, zh = rec.zlo[r0:r1], rec.zhi[r0:r1]
            m = zl + zh
            m *= 0.5
            half = zh - zl
            half *= 0.5
            blo, bhi = m - half, np.add(m, half, out=m)
            del half
            c0, c1 = np.searchsorted(ridx, (r0, r1))
            here = ridx[c0:c1] - r0
            blo[here] = c_lo[c0:c1]
            bhi[here] = c_hi[c0:c1]
            kb = keep[c0:c1]
            if kb.all():
                o1 = o0 + (r1 - r0)
                out.tow[o0:o1] = rec.tow[r0:r1]
                out.i[o0:o1] = rec.i[r0:r1]
                out.j[o0:o1] = rec.j[r0:r1]
                out.zlo[o0:o1] = blo
                out.zhi[o0:o1] = bhi
            else:
                kk = np.ones(r1 - r0, bool)
                kk[here] = kb
                o1 = o0 + int(np.count_nonzero(kk))
                out.tow[o0:o1] = rec.tow[r0:r1][kk]
                out.i[o0:o1] = rec.i[r0:r1][kk]
                out.j[o0:o1] = rec.j[r0:r1][kk]
                out.zlo[o0:o1] = blo[kk]
                out.zhi[o0:o1] = bhi[kk]
            o0 = o1
        del c_lo, c_hi, keep, ridx
        rec = out
    abut_arr = np.concatenate(abut).astype(np.int32) if abut else np.zeros((0, 4), np.int32)
    return rec, abut_arr, info
