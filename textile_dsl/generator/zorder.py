"""Step 4: z-ordering at multiply occupied grid points (Sections 3.3(c), 3.4(b)).

Records are grouped by grid point with one ``lexsort``; points with the same number k
of cohabiting tows are processed together as (P, k) arrays and (P, k, k) pair matrices
(k is small: 2-10), so there is no Python loop over grid points and the cost grows
with the number of occupied points, not with tows^2.

At each point (all steps vectorised over the points of a batch):

1. Error pairs (a, b): intervals overlapping by more than ``Z_TOL`` (any two tows: each
   starts more than ``Z_TOL`` below the other's top, so a zero-length record strictly inside
   another tow's interval is an overlap), or O^(z)[a, b] = +1 (a must be above b) while a's
   bottom is below b's top (Eq. 6).  Every record takes part, zero-length ones included (the
   edge-retreat abutment markers, sections squeezed to a point): a record carries no material
   there, but it is the tow's boundary at that point and must be on its side of every other
   tow; re-stacking moves it (length 0) to its place in the stack.
2. Subsets: the connected components of the error graph, accumulated over iterations
   (a component matrix M, closed transitively by repeated boolean matrix products) —
   step (iv): subsets that come to overlap after re-stacking merge and are redone.
3. Order in a subset: a above b if O^(z)[a, b] = +1; for a same-genus pair, if some
   member c of the subset has a > c > b by O^(z) (or b > c > a), else their current
   order (by mid-point) is kept (the indeterminate case).  The position of a is the
   number of subset members below it (ties from conflicting rules broken by current
   order).
4. Re-stack the subset as contiguous intervals, bottom to top in that order, each with
   its length unchanged, the block's centre of mass
   ``sum(zhi^2 - zlo^2) / (2 sum(zhi - zlo))`` unchanged.

With ``anchor`` (:mod:`.section_shift`, issue 12) step 4 places each block on its anchor, the
member of lowest priority, instead of keeping its centre of mass.

The batch loops until no error is left (or a cap of k + 4 rounds; remaining errors,
which need a cyclic O^(z) among cohabiting tows, are counted and reported).

Notes
-----
O(sum over points of k^3) with k the local number of tows; one sort of all records.
"""

from __future__ import annotations

import numpy as np

from textile_dsl._util import segment_ids
from textile_dsl.geometry import Z_TOL

__all__ = ["zorder", "group_points", "size_classes", "pair_errors"]

#: points per block of the (P, k, k) pair arithmetic (bounds its float temporaries)
_BLOCK = 32768


def group_points(key: np.ndarray):
    """Group records by grid point: (order, starts, sizes), arbitrary order inside a group.

    One unstable ``argsort`` of the int64 point ids (much faster than a multi-key
    ``lexsort``); use :func:`size_classes` to get each group sorted by z.
    """
    order = np.argsort(key)
    ks = key[order]
    R = len(ks)
    # record indices fit int32 (the generator refuses more than MAX_RECORDS records): half the memory
    idx = np.int32 if R < 2**31 - 1 else np.int64
    order = order.astype(idx)
    if R == 0:
        e = np.zeros(0, idx)
        return order, e, e
    brk = np.empty(R, bool)
    brk[0] = True
    np.not_equal(ks[1:], ks[:-1], out=brk[1:])
    del ks
    starts = np.flatnonzero(brk).astype(idx)
    del brk
    sizes = np.diff(np.append(starts, R).astype(idx))
    return order, starts, sizes


def size_classes(order, starts, sizes, zkey=None, kmin=2):
    """Yield (k, I) for each group size k >= kmin: I (P, k) record indices, rows sorted by ``zkey``."""
    for k in np.unique(sizes[sizes >= kmin]):
        k = int(k)
        I = order[starts[sizes == k][:, None] + np.arange(k, dtype=starts.dtype)]
        if zkey is not None and k == 2:  # a stable sort of two: swap where the second is strictly lower
            z = zkey[I]
            swap = z[:, 1] < z[:, 0]
            del z
            I[swap] = I[swap][:, ::-1]
        elif zkey is not None and k > 1:
            I = np.take_along_axis(I, np.argsort(zkey[I], axis=1, kind="stable"), axis=1)
        yield k, I


def pair_errors(lo: np.ndarray, hi: np.ndarray, O: np.ndarray) -> np.ndarray:
    """(P, k, k) error matrix: overlap, or violation of O^(z) (Eq. 6)."""
    P, k = lo.shape
    E = np.empty((P, k, k), bool)
    # in blocks of points: the (P, k, k) float temporaries stay small (element-wise, same bits)
    for a in range(0, P, _BLOCK):
        b = min(a + _BLOCK, P)
        lo_, hi_ = lo[a:b], hi[a:b]
        lo_a, hi_b = lo_[:, :, None], hi_[:, None, :]
        below = lo_a < hi_b - Z_TOL  # a starts below b's top
        ov = below & below.transpose(0, 2, 1)  # and b below a's top: overlap (zero length included)
        viol = (O[a:b] == 1) & below
        np.bitwise_or(ov, viol, out=E[a:b])
        E[a:b] |= viol.transpose(0, 2, 1)
    E[:, np.arange(k), np.arange(k)] = False
    return E


def _closure(M: np.ndarray) -> np.ndarray:
    k = M.shape[1]
    steps = max(1, int(np.ceil(np.log2(max(k, 2)))))
    for _ in range(steps):
        Mf = M.astype(np.float32)
        M = np.matmul(Mf, Mf) > 0
    return M


def _anchors(ln, bid, prio):
    """Per block: its anchor (the member of lowest priority with a positive length) and whether
    it has one (:func:`zorder`'s ``anchor``); records sorted into blocks ``bid``."""
    n = len(ln)
    key = np.where(np.isfinite(prio) & (ln > Z_TOL), prio, np.inf)
    first = np.lexsort((key, bid))
    head = np.empty(n, bool)
    head[0] = True
    head[1:] = bid[first[1:]] != bid[first[:-1]]
    pin = first[head]  # one member per block, blocks in order
    return pin, np.isfinite(key[pin])


def _restack(lo, hi, O, G, M, prio=None):
    """Re-stack each nontrivial component of every point (arrays (P, k) / (P, k, k)).

    ``prio`` (P, k): anchor priorities (:func:`zorder`), None for the centre-of-mass rule.
    """
    P, k = lo.shape
    mid = 0.5 * (lo + hi)
    up = O == 1
    upM = (up & M).astype(np.float32)
    ind = np.matmul(upM, upM) > 0  # a > c > b with c in the component
    same = G[:, :, None] == G[:, None, :]
    indT = ind.transpose(0, 2, 1)
    det_above = np.where(same, ind & ~indT, up)
    det_below = np.where(same, indT & ~ind, O == -1)
    ar = np.arange(k)
    cur_above = (mid[:, :, None] > mid[:, None, :]) | (
        (mid[:, :, None] == mid[:, None, :]) & (ar[:, None] > ar[None, :])
    )
    above = det_above | (~det_above & ~det_below & cur_above)
    rank = (M & above).sum(axis=2)
    label = np.argmax(M, axis=2)
    csize = M.sum(axis=2)
    pid = segment_ids(np.full(P, k))
    o = np.lexsort((mid.ravel(), rank.ravel(), label.ravel(), pid))
    lo_s, hi_s = lo.ravel()[o], hi.ravel()[o]
    lab_s, pid_s = label.ravel()[o], pid[o]
    ln = hi_s - lo_s
    n = len(o)
    brk = np.empty(n, bool)
    brk[0] = True
    brk[1:] = (lab_s[1:] != lab_s[:-1]) | (pid_s[1:] != pid_s[:-1])
    bstart = np.flatnonzero(brk)
    bid = np.cumsum(brk) - 1
    L = np.add.reduceat(ln, bstart)
    m1 = np.add.reduceat(0.5 * (hi_s * hi_s - lo_s * lo_s), bstart)
    mm = np.add.reduceat(0.5 * (hi_s + lo_s), bstart) / np.diff(np.append(bstart, n))
    centre = np.where(L > 0, m1 / np.where(L > 0, L, 1.0), mm)
    base = centre - 0.5 * L
    cs = np.cumsum(ln)
    cs_ex = np.concatenate([[0.0], cs[:-1]])
    off = cs_ex[bstart][bid]
    new_lo = base[bid] + (cs_ex - off)
    new_hi = base[bid] + (cs - off)
    if prio is not None:  # blocks with an anchor: stacked from the anchor's bottom, which stays
        pin, ok = _anchors(ln, bid, prio.ravel()[o])
        ok = ok[bid]
        ref = cs_ex[pin][bid]
        new_lo = np.where(ok, lo_s[pin][bid] + (cs_ex - ref), new_lo)
        new_hi = np.where(ok, lo_s[pin][bid] + (cs - ref), new_hi)
    move = csize.ravel()[o] > 1
    lo_f, hi_f = lo.ravel().copy(), hi.ravel().copy()
    lo_f[o[move]] = new_lo[move]
    hi_f[o[move]] = new_hi[move]
    return lo_f.reshape(P, k), hi_f.reshape(P, k)


def _two(zlo, zhi, tow, I, Oz, genus, info, anchor=None):
    """The common two-tow points, with 1-D arrays (no pair matrices); modifies zlo, zhi in place.

    Columns of ``I`` are sorted by mid-point.  A pair in error is re-stacked with the tow
    that must be on top (O^(z) = +1, or the current upper one when indeterminate) above.
    """
    a, b = I[:, 0], I[:, 1]  # a: lower mid-point
    la, ha, lb, hb = zlo[a], zhi[a], zlo[b], zhi[b]
    o = Oz[tow[a], tow[b]]
    a_below = la < hb - Z_TOL  # a starts below b's top
    b_below = lb < ha - Z_TOL
    # overlap (a zero-length record strictly inside the other's interval included), or Eq. (6)
    err = (a_below & b_below) | ((o == 1) & a_below) | ((o == -1) & b_below)
    if not err.any():
        return
    a, b, o = a[err], b[err], o[err]
    la, ha, lb, hb = la[err], ha[err], lb[err], hb[err]
    top_is_a = o == 1  # otherwise b (o == -1 or indeterminate: keep the current order)
    lena, lenb = ha - la, hb - lb
    L = lena + lenb
    m1 = 0.5 * (ha * ha - la * la + hb * hb - lb * lb)
    centre = np.where(L > 0, m1 / np.where(L > 0, L, 1.0), 0.25 * (la + ha + lb + hb))
    base = centre - 0.5 * L
    len_bot = np.where(top_is_a, lenb, lena)
    if anchor is not None:  # the anchor (lower priority, positive length) keeps its place
        pa, pb = anchor[a], anchor[b]
        p_top = np.where(top_is_a, pa, pb)
        p_bot = np.where(top_is_a, pb, pa)
        p_top = np.where(L - len_bot > Z_TOL, p_top, np.inf)
        p_bot = np.where(len_bot > Z_TOL, p_bot, np.inf)
        keep_bot = np.isfinite(p_bot) & (p_bot <= p_top)
        keep_top = np.isfinite(p_top) & (p_top < p_bot)
        lo_top = np.where(top_is_a, la, lb)
        base = np.where(keep_bot, np.where(top_is_a, lb, la), base)
        base = np.where(keep_top, lo_top - len_bot, base)
        cut = np.where(keep_top, lo_top, base + len_bot)
        top = np.where(keep_top, np.where(top_is_a, ha, hb), base + L)
    else:
        cut = base + len_bot
        top = base + L
    zlo[a] = np.where(top_is_a, cut, base)
    zhi[a] = np.where(top_is_a, top, cut)
    zlo[b] = np.where(top_is_a, base, cut)
    zhi[b] = np.where(top_is_a, cut, top)
    info["zorder_points"] += int(err.sum())
    info["zorder_records_moved"] += 2 * int(err.sum())
    info["zorder_rounds"] = max(info["zorder_rounds"], 1)


def zorder(
    zlo: np.ndarray,
    zhi: np.ndarray,
    tow: np.ndarray,
    key: np.ndarray | None,
    Oz: np.ndarray,
    genus: np.ndarray,
    *,
    groups=None,
    copy: bool = True,
    anchor: np.ndarray | None = None,
):
    """Correct z-ordering errors at every multiply occupied grid point.

    Parameters
    ----------
    zlo, zhi : ndarray (R,)
        Intervals of all records (modified copies are returned).
    tow : ndarray (R,)
    key : ndarray (R,) of int64, or None
        Grid point id of each record (``i * Ny + j``); only read when ``groups`` is not given.
    Oz : ndarray (N_t, N_t)
    genus : ndarray (N_t,)
    groups : (order, starts, sizes), optional
        :func:`group_points` of ``key``, when the caller has it (computed here otherwise).
    copy : bool
        Correct copies of ``zlo``, ``zhi`` (default); False corrects them in place.
    anchor : ndarray (R,) of float, optional
        Where the re-stacked block sits.  None (default): its centre of mass is unchanged
        (Section 3.4(b)).  Else a priority per record (inf: never an anchor): the block's
        member of lowest priority with a positive length keeps its interval and the others
        are stacked contiguously on it (lengths kept), :mod:`.section_shift`.

    Returns
    -------
    zlo, zhi, info
        Corrected intervals and counters (points with errors, records moved, rounds,
        unresolved points).
    """
    if copy:
        zlo = zlo.copy()
        zhi = zhi.copy()
    info = {"zorder_points": 0, "zorder_records_moved": 0, "zorder_rounds": 0, "zorder_unresolved": 0}
    if groups is None:
        if key is None:
            raise TypeError("the grid point key is needed when the grouping is not given")
        groups = group_points(key)
    order, starts, sizes = groups
    zmid = np.add(zlo, zhi)
    zmid *= 0.5
    for k, I in size_classes(order, starts, sizes, zmid):
        if k == 2:
            _two(zlo, zhi, tow, I, Oz, genus, info, anchor)
            continue
        T = tow[I]
        O = Oz[T[:, :, None], T[:, None, :]]
        lo, hi = zlo[I], zhi[I]  # zlo[I], zhi[I] keep the values before this class's corrections
        touched = np.zeros(len(I), bool)
        M = np.broadcast_to(np.eye(k, dtype=bool), (len(I), k, k)).copy()
        act = np.arange(len(I))
        first = True
        for rnd in range(k + 4):
            E = pair_errors(lo[act], hi[act], O[act])
            bad = E.any(axis=(1, 2))
            if first:
                info["zorder_points"] += int(bad.sum())
                first = False
            act = act[bad]
            if len(act) == 0:
                break
            info["zorder_rounds"] = max(info["zorder_rounds"], rnd + 1)
            touched[act] = True
            Ma = _closure(M[act] | E[bad])
            M[act] = Ma
            prio = None if anchor is None else anchor[I[act]]
            lo[act], hi[act] = _restack(lo[act], hi[act], O[act], genus[T[act]], Ma, prio)
        else:
            E = pair_errors(lo[act], hi[act], O[act])
            info["zorder_unresolved"] += int(E.any(axis=(1, 2)).sum())
        del E, O, M
        It = I[touched]  # only re-stacked points can have moved records
        moved = (lo[touched] != zlo[It]) | (hi[touched] != zhi[It])
        info["zorder_records_moved"] += int(moved.sum())
        zlo[It] = lo[touched]
        zhi[It] = hi[touched]
    return zlo, zhi, info
