"""Step 4: z-ordering at multiply occupied grid points (Sections 3.3(c), 3.4(b)).

Records are grouped by grid point with one ``argsort``; points with the same number k
of cohabiting tows are processed together (k is small: 2-10), so there is no Python loop
over grid points and the cost grows with the number of occupied points, not with tows^2.
A class is worked on in blocks of :data:`BLOCK_POINTS` points (gathered, sorted by mid-point
by counting, corrected, written back: bounded temporaries that stay in cache; the one sum
that runs across points, the re-stacking's running sum, is carried from block to block, so
the bytes do not depend on the block size).  A block is first screened pair by pair (:func:`point_errors`, 1-D arrays); only its points
in error get pair matrices, in the transposed layout (k, P) / (k, k, P) (points along the
contiguous last axis, so every array operation runs over long rows), and boolean matrix
products and closures are written out over the k records (no float matrix products).

At each point (all steps vectorised over the points of a batch):

1. Error pairs (a, b): intervals overlapping by more than ``Z_TOL`` (any two tows: each
   starts more than ``Z_TOL`` below the other's top, so a zero-length record strictly inside
   another tow's interval is an overlap), or O^(z)[a, b] = +1 (a must be above b) while a's
   bottom is below b's top (Eq. 6).  Every record takes part, zero-length ones included (the
   edge-retreat abutment markers, sections squeezed to a point): a record carries no material
   there, but it is the tow's boundary at that point and must be on its side of every other
   tow; re-stacking moves it (length 0) to its place in the stack.
2. Subsets: the connected components of the error graph, accumulated over iterations
   (a component matrix M, closed transitively by Warshall's k steps) —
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
O(sum over points of k^3) with k the local number of tows; one sort of all records (the
grouping), none in the z-ordering itself.  Memory beyond the intervals: one block.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from textile_dsl.geometry import Z_TOL

#: Anchor priorities (mean section thicknesses, mm) closer than this are a tie, decided by the
#: stacking order (the lower member keeps its place).  Ours: far above the round-off of a mean
#: (1e-16 mm), far below any real difference of thickness; without it, sections of equal nominal
#: thickness were told apart by their round-off, which differs between a specimen and its tiling.
ANCHOR_TOL = 1e-9

__all__ = [
    "ANCHOR_TOL",
    "zorder",
    "group_points",
    "drop_from_groups",
    "size_classes",
    "pair_errors",
    "point_errors",
    "row_order",
]


#: Records per block of the sorted keys in :func:`group_points` (ours: bounds a temporary).
_GROUP_BLOCK = 1 << 18


def group_points(key: np.ndarray):
    """Group records by grid point: (order, starts, sizes), records in index order inside a group.

    One stable ``argsort`` of the int64 point ids (much faster than a multi-key ``lexsort``; the
    records come in runs of increasing ids, which the stable sort merges).  Stable, so that the
    grouping is defined by the records alone, not by the tie order of the CPU's sort kernel
    (numpy's unstable sort differs between SIMD variants), and so that removing records keeps it
    (:func:`drop_from_groups`).  Use :func:`size_classes` to get each group sorted by z.
    """
    R = len(key)
    # record indices fit int32 (the generator refuses more than MAX_RECORDS records): half the memory
    idx = np.int32 if R < 2**31 - 1 else np.int64
    # the int64 permutation is freed at once
    order: npt.NDArray[np.signedinteger] = np.argsort(key, kind="stable").astype(idx)
    if R == 0:
        e = np.zeros(0, idx)
        return order, e, e
    brk = np.empty(R, bool)
    brk[0] = True
    # the sorted keys a block at a time (no full-length copy of them): a group starts where they change
    for b0 in range(0, R - 1, _GROUP_BLOCK):
        ks = key.take(order[b0 : b0 + _GROUP_BLOCK + 1])
        np.not_equal(ks[1:], ks[:-1], out=brk[b0 + 1 : b0 + len(ks)])
    starts = np.flatnonzero(brk).astype(idx)
    del brk
    sizes = np.diff(np.append(starts, R).astype(idx))
    return order, starts, sizes


def drop_from_groups(groups, drop: np.ndarray):
    """:func:`group_points` of the records left after removing the records ``drop``.

    ``groups`` is :func:`group_points` of R records and ``drop`` sorted unique indices among them;
    the remaining records are renumbered in order (as :func:`~.discretize.compact` leaves them).
    Because the grouping sorts stably, the result equals :func:`group_points` of the remaining
    records' keys, without sorting again.

    Notes
    -----
    O(R) for the renumbering plus O(m log R) for the m removed records; no sort of the keys.

    Examples
    --------
    >>> import numpy as np
    >>> key = np.array([5, 3, 5, 3, 7])
    >>> g = drop_from_groups(group_points(key), np.array([1, 4]))
    >>> [a.tolist() for a in g] == [a.tolist() for a in group_points(np.array([5, 5, 3]))]
    True
    """
    order, starts, sizes = groups
    drop = np.asarray(drop, np.int64)
    if len(drop) == 0:
        return order, starts, sizes
    R = len(order)
    gone = np.zeros(R, bool)
    gone[drop] = True
    gone_at = gone[order]  # which positions of the grouping held a removed record
    pos = np.flatnonzero(gone_at)
    del gone
    new_order = order[~gone_at]
    del gone_at
    new_order -= np.searchsorted(drop, new_order).astype(new_order.dtype)  # renumber in order
    g = np.searchsorted(starts, pos, side="right") - 1  # the group of each removed position
    new_sizes = sizes - np.bincount(g, minlength=len(sizes)).astype(sizes.dtype)
    new_sizes = new_sizes[new_sizes > 0]
    new_starts = np.zeros(len(new_sizes), starts.dtype)
    np.cumsum(new_sizes[:-1], out=new_starts[1:])
    return new_order, new_starts, new_sizes


def size_classes(order, starts, sizes, zkey=None, kmin=2):
    """Yield (k, I) for each group size k >= kmin: I (P, k) record indices, rows sorted by ``zkey``.

    Rows are sorted stably (records of equal ``zkey`` keep their order in ``order``); the
    group sizes come in increasing order.
    """
    if len(sizes) == 0:
        return
    count = np.bincount(sizes)  # the group sizes present, without sorting the sizes
    for k in np.flatnonzero(count[kmin:]) + kmin:
        k = int(k)
        I = order[starts[sizes == k][:, None] + np.arange(k, dtype=starts.dtype)]
        if zkey is not None and k == 2:  # a stable sort of two: swap where the second is strictly lower
            z = zkey[I]
            swap = z[:, 1] < z[:, 0]
            del z
            I[swap] = I[swap][:, ::-1]
        elif zkey is not None and k > 1:
            It = np.ascontiguousarray(I.T)  # (k, P): one row per record position
            dst = _sort_positions(zkey.take(It))
            if dst is None:  # a NaN key: the stable argsort itself
                del It
                srt = np.argsort(zkey[I], axis=1, kind="stable")
                srt += np.arange(0, srt.size, k)[:, None]  # flat positions (a faster take_along_axis)
                I = I.ravel().take(srt)
                del srt  # not kept alive in this frame while the caller works on I
            else:
                out = np.empty_like(It)
                out.ravel()[dst.ravel()] = It.ravel()
                del dst, It
                I = np.ascontiguousarray(out.T)
                del out
        yield k, I


def _sort_positions(z: np.ndarray) -> np.ndarray | None:
    """Where the stable sort of every point by ``z`` puts each record, or None if ``z`` has a NaN.

    ``z`` (k, P), one row per record position.  Returns (k, P) flat positions in the sorted
    transposed layout (``rank * P + p``, the rank of record a of point p among the point's k
    records, ties by position): equal to a stable ``argsort`` along each point for finite keys,
    k (k - 1) / 2 comparisons of rows, no sort (k is small).
    """
    k, P = z.shape
    if np.isnan(z).any():
        return None
    rank = np.zeros((k, P), np.int8 if k < 127 else np.intp)  # counts up to k - 1: exact
    c = np.empty(P, bool)
    for a in range(k):
        for b in range(a + 1, k):
            np.less(z[b], z[a], out=c)  # b is strictly lower: before a; otherwise a (the earlier) first
            rank[a] += c
            np.logical_not(c, out=c)
            rank[b] += c
    dst = rank.astype(np.intp)
    del rank
    dst *= P
    dst += np.arange(P)
    return dst


def _pair_errors_t(lo: np.ndarray, hi: np.ndarray, O: np.ndarray) -> np.ndarray:
    """:func:`pair_errors` in the transposed layout: ``lo``, ``hi`` (k, P), ``O`` and result (k, k, P)."""
    k = lo.shape[0]
    below = lo[:, None, :] < (hi - Z_TOL)[None, :, :]  # a starts below b's top
    E = below & below.transpose(1, 0, 2)  # and b below a's top: overlap (zero length included)
    viol = O == 1
    viol &= below
    del below
    E |= viol
    E |= viol.transpose(1, 0, 2)
    E[np.arange(k), np.arange(k)] = False
    return E


def pair_errors(lo: np.ndarray, hi: np.ndarray, O: np.ndarray) -> np.ndarray:
    """(P, k, k) error matrix: overlap, or violation of O^(z) (Eq. 6).

    ``E[p, a, b]`` for records a, b of point p (``lo``, ``hi`` (P, k), ``O`` (P, k, k)): their
    intervals overlap by more than ``Z_TOL`` (each starts below the other's top), or
    ``O[p, a, b] = +1`` while a starts below b's top (or the same with a and b exchanged).
    """
    E = _pair_errors_t(np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T), O.transpose(1, 2, 0))
    return np.ascontiguousarray(E.transpose(2, 0, 1))


def point_errors(lo: np.ndarray, hi: np.ndarray, T: np.ndarray, Oz) -> np.ndarray:
    """(P,) True where some pair of the point is in error: ``pair_errors(lo, hi, O).any(axis=(1, 2))``.

    ``lo``, ``hi``, ``T`` (k, P): intervals and tows of the k records of each point (one row per
    record position, the transposed layout).  Pair by pair (k (k - 1) / 2 pairs, 1-D arrays),
    without the (P, k, k) matrices: the comparisons of :func:`pair_errors`, both O^(z) entries
    of each pair looked up.
    """
    k, P = lo.shape
    bad = np.zeros(P, bool)
    top = hi - Z_TOL
    dense = isinstance(Oz, np.ndarray) and Oz.ndim == 2
    if dense:  # flat positions in Oz: row offsets once, one addition per lookup
        flat_oz = Oz.ravel()
        Ti = T.astype(np.intp)
        Tn = Ti * Oz.shape[1]
    for a in range(k):
        for b in range(a + 1, k):
            a_below = lo[a] < top[b]  # a starts below b's top
            b_below = lo[b] < top[a]
            err = a_below & b_below  # overlap (a zero-length record inside the other's included)
            if dense:
                o_ab, o_ba = flat_oz.take(Tn[a] + Ti[b]), flat_oz.take(Tn[b] + Ti[a])
            else:
                o_ab, o_ba = _lookup(Oz, T[a], T[b]), _lookup(Oz, T[b], T[a])
            err |= (o_ab == 1) & a_below  # a must be above b
            err |= (o_ba == 1) & b_below
            bad |= err
    return bad


def _lookup(Oz, m: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``Oz[m, n]`` (broadcast); for a dense array as one flat ``take`` (the same entries)."""
    if isinstance(Oz, np.ndarray) and Oz.ndim == 2:
        nt = Oz.shape[1]
        flat = m.astype(np.intp) * nt + n  # broadcast: (k, 1, P) and (1, k, P) give (k, k, P)
        return Oz.ravel().take(flat)
    return Oz[m, n]


def _closure(M: np.ndarray) -> np.ndarray:
    """Transitive closure of reflexive boolean relations, (k, k, P) (Warshall: k steps).

    Step c ``M |= M[:, c] outer M[c, :]`` admits record c as an intermediate node; after all k
    steps every path is closed.  Boolean arithmetic only: exactly the closure, whatever way
    it is computed.
    """
    M = M.copy()
    k = M.shape[0]
    tmp = np.empty_like(M)
    for c in range(k):
        np.logical_and(M[:, c, None, :], M[None, c, :, :], out=tmp)
        M |= tmp
    return M


def _bool_matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Boolean product of (k, k, P) relations: ``out[a, b, p] = any_c A[a, c, p] & B[c, b, p]``."""
    k = A.shape[0]
    out = A[:, 0, None, :] & B[None, 0, :, :]
    tmp = np.empty_like(out)
    for c in range(1, k):
        np.logical_and(A[:, c, None, :], B[None, c, :, :], out=tmp)
        out |= tmp
    return out


def row_order(key: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Permutation sorting the records of every point by (``key``, ``z``, position), points kept.

    ``key``, ``z`` (k, P): one row per record position (the transposed layout).  The result
    indexes the point-major flattening ``x.T.ravel()`` (record a of point p at ``p k + a``) and
    equals ``np.lexsort((z.T.ravel(), key.T.ravel(), point))`` (points in order, each sorted
    stably by ``key`` then ``z``) for finite ``z``: it counts, for each record, the records of
    its point that sort before it ((k, k, P) comparisons, no sort: k is small).  Any NaN in
    ``z`` falls back to ``np.lexsort``.
    """
    k, P = key.shape
    if P == 0 or np.isnan(z).any():
        point = np.repeat(np.arange(P), k)
        return np.lexsort((z.T.ravel(), key.T.ravel(), point))
    ka, kb = key[:, None, :], key[None, :, :]
    za, zb = z[:, None, :], z[None, :, :]
    # [a, b]: b before a: lower key, or the same key and (lower z, or the same z and lower position)
    before = zb < za
    for a in range(1, k):
        for b in range(a):
            np.less_equal(z[b], z[a], out=before[a, b])
    before &= kb == ka
    before |= kb < ka
    pos = before.sum(axis=1, dtype=np.intp)  # (k, P): rank of record a within its point
    del before
    pos += np.arange(0, P * k, k)
    o = np.empty(P * k, np.intp)
    o[pos.ravel()] = (np.arange(P)[None, :] * k + np.arange(k)[:, None]).ravel()
    return o


def _anchors(ln, bid, prio, bstart=None):
    """Per block: its anchor and whether it has one (:func:`zorder`'s ``anchor``).

    The anchor is the member of lowest priority with a positive length, priorities within
    :data:`ANCHOR_TOL` of the lowest being a tie won by the first member of the block (the
    lowest in the stack).  ``ln``, ``bid``, ``prio``: the records sorted into blocks (``bid``
    non-decreasing, members in stacking order); ``bstart``: the first record of each block, when
    the caller has it (found from ``bid`` otherwise).
    """
    n = len(ln)
    key = np.where(np.isfinite(prio) & (ln > Z_TOL), prio, np.inf)
    if bstart is None:
        head = np.empty(n, bool)
        head[0] = True
        np.not_equal(bid[1:], bid[:-1], out=head[1:])
        bstart = np.flatnonzero(head)
    low = np.minimum.reduceat(key, bstart)
    cand = np.where(key <= low[bid] + ANCHOR_TOL, np.arange(n), n)
    pin = np.minimum.reduceat(cand, bstart)  # one member per block, blocks in order
    ok = np.isfinite(low)
    return np.where(ok, pin, bstart), ok


def _restack(lo, hi, O, G, M, prio=None, carry=None):
    """Re-stack each nontrivial component of every point: ``lo``, ``hi``, ``G`` (k, P); ``O``, ``M`` (k, k, P).

    ``prio`` (k, P): anchor priorities (:func:`zorder`), None for the centre-of-mass rule.
    ``carry``: a one-element list, the running sum of the interval lengths of the records
    re-stacked before these ones in the same round of the same size class (None: these are the
    first); it is continued here and updated, so that a class worked on in blocks of points
    gives the same bytes as one call with all of them.
    """
    k, P = lo.shape
    mid = 0.5 * (lo + hi)
    up = O == 1
    upM = up & M
    ind = _bool_matmul(upM, upM)  # a > c > b with c in the component
    del upM
    same = G[:, None, :] == G[None, :, :]
    indT = ind.transpose(1, 0, 2)
    det_above = up.copy()  # np.where(same, ind & ~indT, up), the same booleans
    np.copyto(det_above, ind & ~indT, where=same)
    det_below = O == -1  # np.where(same, indT & ~ind, O == -1)
    np.copyto(det_below, indT & ~ind, where=same)
    del ind, indT, up, same
    # current order: a above b if its mid-point is higher, or equal with a later position
    cur_above = mid[:, None, :] > mid[None, :, :]
    for a in range(1, k):
        for b in range(a):
            np.greater_equal(mid[a], mid[b], out=cur_above[a, b])
    # det_above | (~det_above & ~det_below & cur_above), simplified (the same booleans)
    cur_above &= ~det_below
    above = np.logical_or(det_above, cur_above, out=cur_above)
    del det_above, det_below
    above &= M
    small = np.int16 if k * (k + 1) < 2**15 else np.intp  # ranks and labels (< k): exact either way
    rank = above.sum(axis=1, dtype=small)  # (k, P)
    del above
    # label: the first member of the record's component (M is reflexive: a row is never empty)
    label = np.full((k, P), k - 1, small)
    for b in range(k - 2, -1, -1):
        label[M[:, b, :]] = b
    csize = M.sum(axis=1, dtype=small)
    # sort each point's records by (component, rank, mid-point): label < k and rank < k
    label_key = label * k
    label_key += rank
    o = row_order(label_key, mid)
    del label_key, rank
    lo_p, hi_p = lo.T.flatten(), hi.T.flatten()  # point-major copies (the input stays as it is)
    lo_s, hi_s = lo_p[o], hi_p[o]
    lab_s = label.T.ravel()[o]
    ln = hi_s - lo_s
    n = len(o)
    # o keeps every point's k records together, in point order: a block (component) breaks at
    # a change of label or at the first record of a point
    brk = np.empty(n, bool)
    brk[0] = True
    np.not_equal(lab_s[1:], lab_s[:-1], out=brk[1:])
    brk[::k] = True
    bstart = np.flatnonzero(brk)
    bid = np.cumsum(brk) - 1
    L = np.add.reduceat(ln, bstart)
    sq = np.multiply(hi_s, hi_s)
    sq -= lo_s * lo_s
    sq *= 0.5  # 0.5 (hi^2 - lo^2), the same operations in place
    m1 = np.add.reduceat(sq, bstart)
    del sq
    pos_len = L > 0
    if pos_len.all():  # the usual case: no block of zero-length records only
        centre = m1 / L
    else:
        mm = np.add.reduceat(0.5 * (hi_s + lo_s), bstart) / np.diff(np.append(bstart, n))
        centre = np.where(pos_len, m1 / np.where(pos_len, L, 1.0), mm)
    base = centre - 0.5 * L
    # the running sum over all records of the call, as before (its rounding is part of the bytes)
    if carry is None or carry[0] is None:
        cs = np.cumsum(ln)
        cs_ex = np.concatenate([[0.0], cs[:-1]])
    else:  # continue the sequential sum of the earlier blocks: the same additions, in order
        cs = np.cumsum(np.concatenate([[carry[0]], ln]))
        cs_ex = cs[:-1]
        cs = cs[1:]
    if carry is not None and n:
        carry[0] = cs[-1]
    # only the records of components of two or more move: their new intervals, element by element
    mi = np.flatnonzero(csize.T.ravel()[o] > 1)
    b = bid[mi]
    cs_ex_m, cs_m = cs_ex[mi], cs[mi]
    off = cs_ex[bstart][b]
    new_lo = base[b] + (cs_ex_m - off)
    new_hi = base[b] + (cs_m - off)
    if prio is not None:  # blocks with an anchor: stacked from the anchor's bottom, which stays
        pin, ok = _anchors(ln, bid, prio.T.ravel()[o], bstart)
        ok = ok[b]
        ref = cs_ex[pin][b]
        a_lo = lo_s[pin][b]
        new_lo = np.where(ok, a_lo + (cs_ex_m - ref), new_lo)
        new_hi = np.where(ok, a_lo + (cs_m - ref), new_hi)
    dst = o[mi]
    lo_p[dst] = new_lo
    hi_p[dst] = new_hi
    return np.ascontiguousarray(lo_p.reshape(P, k).T), np.ascontiguousarray(hi_p.reshape(P, k).T)


def _two(lo, hi, o, info, prio_of=None, It=None):
    """The common two-tow points, with 1-D arrays (no pair matrices).

    ``lo``, ``hi``, ``It`` (2, P): the two records of each point, sorted by mid-point; ``o``
    (P,): O^(z) of the lower one against the upper one.
    A pair in error is re-stacked with the tow that must be on top (O^(z) = +1, or the current
    upper one when indeterminate) above.  ``prio_of(It[:, err])``: anchor priorities of the
    records in error ((2, n)), or None for the centre-of-mass rule.  Returns (err, new_lo,
    new_hi): the points in error and the new intervals of their two records ((2, n) each), or
    None if no point is in error.
    """
    la, ha, lb, hb = lo[0], hi[0], lo[1], hi[1]  # a: lower mid-point
    a_below = la < hb - Z_TOL  # a starts below b's top
    b_below = lb < ha - Z_TOL
    # overlap (a zero-length record strictly inside the other's interval included), or Eq. (6)
    err = (a_below & b_below) | ((o == 1) & a_below) | ((o == -1) & b_below)
    if not err.any():
        return None
    o = o[err]
    la, ha, lb, hb = la[err], ha[err], lb[err], hb[err]
    top_is_a = o == 1  # otherwise b (o == -1 or indeterminate: keep the current order)
    lena, lenb = ha - la, hb - lb
    L = lena + lenb
    m1 = 0.5 * (ha * ha - la * la + hb * hb - lb * lb)
    centre = np.where(L > 0, m1 / np.where(L > 0, L, 1.0), 0.25 * (la + ha + lb + hb))
    base = centre - 0.5 * L
    len_bot = np.where(top_is_a, lenb, lena)
    prio = None if prio_of is None else prio_of(np.compress(err, It, axis=1))
    if prio is not None:  # the anchor (lower priority, positive length) keeps its place
        pa, pb = prio[0], prio[1]
        p_top = np.where(top_is_a, pa, pb)
        p_bot = np.where(top_is_a, pb, pa)
        p_top = np.where(L - len_bot > Z_TOL, p_top, np.inf)
        p_bot = np.where(len_bot > Z_TOL, p_bot, np.inf)
        keep_bot = np.isfinite(p_bot) & (p_bot <= p_top + ANCHOR_TOL)  # a tie keeps the bottom
        keep_top = np.isfinite(p_top) & ~keep_bot
        lo_top = np.where(top_is_a, la, lb)
        base = np.where(keep_bot, np.where(top_is_a, lb, la), base)
        base = np.where(keep_top, lo_top - len_bot, base)
        cut = np.where(keep_top, lo_top, base + len_bot)
        top = np.where(keep_top, np.where(top_is_a, ha, hb), base + L)
    else:
        cut = base + len_bot
        top = base + L
    new_lo = np.stack([np.where(top_is_a, cut, base), np.where(top_is_a, base, cut)])
    new_hi = np.stack([np.where(top_is_a, top, cut), np.where(top_is_a, cut, top)])
    n = int(err.sum())
    info["zorder_points"] += n
    info["zorder_records_moved"] += 2 * n
    info["zorder_rounds"] = max(info["zorder_rounds"], 1)
    return err, new_lo, new_hi


def _fix_points(lo, hi, T, It, Oz, genus, info, prio_of, carry):
    """Correct the points of one block of a size class k > 2: ``lo``, ``hi``, ``T``, ``It`` (k, P).

    Returns (It, lo, hi) of the points in error at the start (their corrected intervals), or
    None.  ``prio_of(It)``: anchor priorities of records, or None; ``carry``: per round, the
    running sum of :func:`_restack` over the earlier blocks of the class.
    """
    k = lo.shape[0]
    bad = point_errors(lo, hi, T, Oz)
    npts = int(np.count_nonzero(bad))
    info["zorder_points"] += npts
    if npts == 0:
        return None
    # only the points in error at the start are ever re-stacked: work on that subset (every
    # later round's points are among them), with its (k, k, P) pair matrices
    if npts < len(bad):
        # compress keeps the (k, P) rows contiguous (a mask index would give point-major order)
        It, lo, hi, T = (np.compress(bad, x, axis=1) for x in (It, lo, hi, T))
    O = _lookup(Oz, T[:, None, :], T[None, :, :])
    G = genus[T]
    del T
    prio = prio_of(It)
    E = _pair_errors_t(lo, hi, O)
    # components of the error graph, accumulated over the rounds (reflexive)
    M = E
    M[np.arange(k), np.arange(k)] = True
    act = np.arange(npts)  # points of the subset still in error
    lo0, hi0 = lo, hi  # _restack returns new arrays: these keep the values before
    for rnd in range(k + 4):
        info["zorder_rounds"] = max(info["zorder_rounds"], rnd + 1)
        if len(carry) <= rnd:
            carry.append([None])
        if rnd == 0:  # all points of the subset: no gathers
            M = _closure(M)
            lo, hi = _restack(lo, hi, O, G, M, prio, carry[rnd])
            E = _pair_errors_t(lo, hi, O)
        else:
            # np.take keeps the points along the contiguous last axis
            Ma = _closure(np.take(M, act, axis=2) | E)
            M[:, :, act] = Ma
            O_a = np.take(O, act, axis=2)
            pa = None if prio is None else np.take(prio, act, axis=1)
            lo_a, hi_a = _restack(
                np.take(lo, act, axis=1),
                np.take(hi, act, axis=1),
                O_a,
                np.take(G, act, axis=1),
                Ma,
                pa,
                carry[rnd],
            )
            lo[:, act], hi[:, act] = lo_a, hi_a
            E = _pair_errors_t(lo_a, hi_a, O_a)
            del Ma, lo_a, hi_a, O_a
        bad = np.any(E, axis=(0, 1))
        act = act[bad]
        if len(act) == 0:
            break
        E = np.compress(bad, E, axis=2)
    else:
        info["zorder_unresolved"] += len(act)
    del E, O, M
    moved = (lo != lo0) | (hi != hi0)
    info["zorder_records_moved"] += int(np.count_nonzero(moved))
    return It, lo, hi


#: Points of a size class worked on together (ours: a trade between the memory of the (k, k, P)
#: pair matrices and the per-call overhead; the results do not depend on it).
BLOCK_POINTS = 1 << 15


def _class_rows(order, s, k: int) -> np.ndarray:
    """(k, P) record indices of the points starting at ``s`` in ``order`` (k records each, unsorted)."""
    It = np.empty((k, len(s)), order.dtype)
    for a in range(k):
        np.take(order, s + a, out=It[a])
    return It


def _sort_block(It, lo, hi):
    """Sort the (k, P) rows of every point by mid-point, stably, as :func:`size_classes` does."""
    k = It.shape[0]
    z = np.add(lo, hi)
    z *= 0.5
    if k == 2:  # a stable sort of two: swap where the second is strictly lower
        swap = z[1] < z[0]
        if swap.any():
            for x in (It, lo, hi):
                x[:, swap] = x[::-1, swap]
        return It, lo, hi
    dst = _sort_positions(z)
    if dst is None:  # a NaN mid-point: the stable argsort itself
        srt = np.argsort(z, axis=0, kind="stable")
        srt *= z.shape[1]
        srt += np.arange(z.shape[1])
        return tuple(x.ravel().take(srt) for x in (It, lo, hi))
    dst = dst.ravel()
    out = []
    for x in (It, lo, hi):
        y = np.empty_like(x)
        y.ravel()[dst] = x.ravel()
        out.append(y)
    return tuple(out)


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
    anchor=None,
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
    anchor : ndarray (R,) of float, or (ndarray (S,), ndarray (R,) of int), optional
        Where the re-stacked block sits.  None (default): its centre of mass is unchanged
        (Section 3.4(b)).  Else a priority per record (inf: never an anchor): the block's
        member of lowest priority with a positive length keeps its interval and the others
        are stacked contiguously on it (lengths kept), :mod:`.section_shift`.  A pair
        ``(prio, sec)`` gives the priority of record r as ``prio[sec[r]]`` (one per section),
        looked up only for the records re-stacked.

    Returns
    -------
    zlo, zhi, info
        Corrected intervals and counters (points with errors, records moved, rounds,
        unresolved points).

    Notes
    -----
    Each size class is worked on in blocks of :data:`BLOCK_POINTS` points: the records of a
    block are gathered, sorted by mid-point (:func:`size_classes`' order), screened and
    corrected, and written back; the classes and blocks hold disjoint records, so the result
    is that of one pass over all points at once, and memory beyond the intervals is that of a
    block.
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
    # genera are only compared for equality: as small codes (the same equalities, faster)
    genus = np.unique(np.asarray(genus), return_inverse=True)[1].astype(
        np.int16 if len(genus) < 2**15 else np.intp
    )
    if anchor is None:

        def prio_of(It):
            return None

    elif isinstance(anchor, tuple):
        sec_prio, rec_sec = anchor

        def prio_of(It):
            return sec_prio[rec_sec[It]]

    else:

        def prio_of(It):
            return anchor[It]

    count = np.bincount(sizes) if len(sizes) else np.zeros(0, np.intp)
    for k in (int(q) for q in np.flatnonzero(count[2:]) + 2):
        sk = starts[sizes == k]  # the points of the class
        carry: list = []  # per round: the running sum of _restack over the earlier blocks
        for b0 in range(0, len(sk), BLOCK_POINTS):
            It = _class_rows(order, sk[b0 : b0 + BLOCK_POINTS], k)
            It, lo, hi = _sort_block(It, zlo.take(It), zhi.take(It))  # take: a faster gather
            T = tow.take(It)
            if k == 2:
                res = _two(lo, hi, _lookup(Oz, T[0], T[1]), info, prio_of, It)
                if res is not None:
                    err, new_lo, new_hi = res
                    It = np.compress(err, It, axis=1)
                    zlo[It], zhi[It] = new_lo, new_hi
                continue
            res = _fix_points(lo, hi, T, It, Oz, genus, info, prio_of, carry)
            if res is not None:
                It, lo, hi = res
                zlo[It] = lo
                zhi[It] = hi
    return zlo, zhi, info
