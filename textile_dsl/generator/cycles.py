"""Step 4a: break O^(z) cycles among the tows cohabiting a grid point, before z-ordering.

O^(z) is a relation between pairs of tows at their crossover; it is not transitive
(Section 2.1(a)).  Where three or more tows happen to share a grid point, their pairwise
rules can form a cycle (e.g. in a triaxial braid: plus over axial, axial over minus, and
minus over plus at an odd crossover whose edge slivers reach an axial tow).  No stacking
satisfies a cycle; the paper notes that such conflicts "virtually never occur" with real
data, as they need re-entrant sections.  Here they come from the thin edge slivers of
discretised ellipses, so each cyclic point is resolved geometrically: the thinnest member
of the cycle whose record is at an edge of its section gives up the point (the record is
dropped, the section stays contiguous), and that section is dilated uniformly in z about
its mid-surface so that its area is unchanged.  Repeated until no point has a cycle.

The points that can hold a cycle are found first, with
:func:`textile_dsl.topology.cycles.cyclic_sets` (one test per distinct set of cohabiting tows,
not per point: the 96 mm angle-interlock panel has about 8 * 10^5 points of three to five
tows but fewer than 10^4 distinct sets); only those points are then examined member by member
with :func:`~textile_dsl.topology.cycles.on_cycle` (the transitive closure of their "above"
matrices), the test the topology checker's rule "stacking" applies to the nominal footprints:
the same question asked of the records, whose zero-length abutment markers are left out of
the relation.  Removing records cannot create a cycle, so every later pass looks only at the
points that were cyclic in the pass before.

Notes
-----
O(sum over points with k >= 3 of k log k) to find the candidate points, plus O(k^3 log k) for
each candidate and O(S + removed records) for the section bookkeeping; a pass that removes
records also compacts the records in place (:meth:`~.discretize.Records.remove`: O(R) moves,
no second set of records) and derives their grouping from the old one
(:func:`~.zorder.drop_from_groups`: the grouping sorts stably, so removing records keeps it).
"""

from __future__ import annotations

import numpy as np

from textile_dsl.generator.discretize import Records, compact
from textile_dsl.generator.zorder import drop_from_groups, group_points, size_classes
from textile_dsl.geometry import Z_TOL
from textile_dsl.topology.cycles import cyclic_sets, on_cycle

__all__ = ["break_cycles", "count_cyclic", "MAX_PASSES"]

#: rounds of record removal before the remaining cyclic points are left to the z-ordering
MAX_PASSES = 8
#: points per block of the (P, k, k) cycle search (bounds its temporaries)
_BLOCK = 32768
#: records per block of the dilation's per-record arithmetic (bounds its temporaries)
_REC_BLOCK = 1 << 18


def _point_ids(rec: Records, ny: int) -> np.ndarray:
    """Grid point id ``i * ny + j`` (int64) of every record, without full-length temporaries."""
    key = rec.i.astype(np.int64)
    key *= ny
    key += rec.j
    return key


def _candidate_rows(rec: Records, Oz, groups, points=None):
    """Yield (k, I): the record indices (P, k) of the points whose tows may hold an O^(z) cycle.

    ``points`` (indices into the grouping's points) restricts the search to those points;
    otherwise every point of three or more records whose set of tows is cyclic
    (:func:`~textile_dsl.topology.cycles.cyclic_sets`) is yielded.  Rows are the grouping's
    order of each point's records, as :func:`~.zorder.size_classes` gives them.
    """
    order, starts, sizes = groups
    if points is None:
        n_tows = int(Oz.shape[0])
        for k, I in size_classes(order, starts, sizes, kmin=3):
            cyc = cyclic_sets(rec.tow[I], Oz, n_tows)
            if cyc.any():
                yield k, I[cyc]
        return
    for k in np.unique(sizes[points]):
        k = int(k)
        if k < 3:
            continue
        pk = points[sizes[points] == k]
        yield k, order[starts[pk][:, None] + np.arange(k, dtype=starts.dtype)]


def _section_areas(rec: Records, secs: np.ndarray, start: np.ndarray) -> np.ndarray:
    """``rec.section_area()[secs]`` computed over the records of ``secs`` only (same bits).

    ``secs``: sorted distinct section indices; ``start``: ``rec.sec_start``.  Each section is
    summed by one ``np.add.reduceat`` segment of its own records, as in ``section_area``.
    """
    out = np.zeros(len(secs))
    cnt = rec.sec_count[secs]
    nz = cnt > 0
    if nz.any():
        s, c = start[secs][nz], cnt[nz]
        idx = _record_ranges(s, c)
        t = rec.zhi[idx] - rec.zlo[idx]
        out[nz] = np.add.reduceat(t, np.cumsum(c) - c)
    return out * rec.sec_dc[secs] * rec.sec_nperp[secs]


def _record_ranges(start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Indices of the records ``start[n] : start[n] + count[n]`` of each n, concatenated."""
    return np.repeat(start - np.cumsum(count) + count, count) + np.arange(int(count.sum()))


def _dilate(rec: Records, touched: np.ndarray) -> None:
    """Dilate the sections ``touched`` (sorted) uniformly in z back to their target areas, in place.

    About each record's mid-point: zlo, zhi = mid -/+ 0.5 (zhi - zlo) f, f = 1 outside the
    touched sections.  The expression is evaluated for every record, as the bits of
    mid -/+ half need, a block of records at a time (no full-length temporaries).
    """
    start = rec.sec_start
    cur = _section_areas(rec, touched, start)
    okf = cur > 0
    ts = touched[okf]
    fac = rec.sec_area[ts] / cur[okf]
    r = _record_ranges(start[ts], rec.sec_count[ts])  # increasing: sections are contiguous, in order
    f = np.repeat(fac, rec.sec_count[ts])
    zlo, zhi = rec.zlo, rec.zhi
    for b0 in range(0, len(zlo), _REC_BLOCK):
        b1 = min(b0 + _REC_BLOCK, len(zlo))
        lo, hi = zlo[b0:b1], zhi[b0:b1]  # views: written back in place
        half = np.subtract(hi, lo)
        half *= 0.5
        a, b = np.searchsorted(r, [b0, b1])
        half[r[a:b] - b0] *= f[a:b]
        np.add(lo, hi, out=hi)
        hi *= 0.5  # hi now holds the mid-points
        np.subtract(hi, half, out=lo)
        np.add(hi, half, out=hi)


def break_cycles(rec: Records, Oz, ny: int):
    """Remove cyclic O^(z) conflicts at grid points (see module docstring).

    ``rec`` is consumed: records are removed from it in place (its arrays become shorter
    views of the same buffers, and ``zlo``, ``zhi`` are rewritten), so that a caller holding it
    does not keep a second set of records alive.  Pass ``rec.copy()`` to keep the input.

    Returns
    -------
    Records, dict
        Records (``rec`` itself, a subset of its records; sections stay contiguous) and counters
        ``cycle_points`` (points that had a cycle), ``cycle_records_removed`` and
        ``cycle_unresolved`` (cyclic points none of whose cyclic members is a section edge).
        ``info["groups"]`` is ``(key, (order, starts, sizes))``, the grid point id of every
        returned record and :func:`~.zorder.group_points` of it, for the later steps to reuse
        (one grouping of the records serves cycles, z-ordering, smoothing and verification).
    """
    info: dict = {"cycle_points": 0, "cycle_records_removed": 0, "cycle_unresolved": 0}
    key = _point_ids(rec, ny)
    groups = group_points(key)
    cyclic_keys = np.zeros(0, np.int64)  # grid point ids of the points cyclic in the previous pass
    for p in range(MAX_PASSES):
        order, starts, sizes = groups
        if p == 0:
            points = None
        else:  # only points cyclic in the previous pass can be cyclic now (records were only removed)
            pkeys = key[order[starts]]
            points = np.searchsorted(pkeys, cyclic_keys)
        sec_start = rec.sec_start
        drops: list[np.ndarray] = []
        still: list[np.ndarray] = []
        unresolved = 0
        for _k, I_all in _candidate_rows(rec, Oz, groups, points):
            for b0 in range(0, len(I_all), _BLOCK):  # blocks of points: bounded (P, k, k) temporaries
                I = I_all[b0 : b0 + _BLOCK]
                T = rec.tow[I]
                O = Oz[T[:, :, None], T[:, None, :]]
                thick_I = rec.zhi[I] - rec.zlo[I]
                cyc = on_cycle(O == 1)
                still.append(key[I[cyc.any(axis=1), 0]])
                # a cycle of zero-length records only is satisfied by putting them at one z (each
                # touches the next); one with a member of positive length can never be
                bad = (cyc & (thick_I > Z_TOL)).any(axis=1)
                if not bad.any():
                    continue
                Ib, cb = I[bad], cyc[bad]
                # is the record the first or last of its section? (the last section starting at or
                # before it is its own: empty sections share the start of the next one)
                sb = np.searchsorted(sec_start, Ib, side="right") - 1
                at_edge = (Ib == sec_start[sb]) | (Ib == sec_start[sb] + rec.sec_count[sb] - 1)
                cand = cb & at_edge
                score = np.where(cand, thick_I[bad], np.inf)
                best = np.argmin(score, axis=1)
                ok = np.isfinite(score[np.arange(len(Ib)), best])
                if p == 0:
                    info["cycle_points"] += int(bad.sum())
                unresolved += int((~ok).sum())
                drops.append(Ib[np.arange(len(Ib)), best][ok])
        cyclic_keys = np.sort(np.concatenate(still)) if still else np.zeros(0, np.int64)
        drop = np.unique(np.concatenate(drops)) if drops else np.zeros(0, np.int64)
        if len(drop) == 0:
            info["cycle_unresolved"] = unresolved
            break
        # a section may lose both edge records in one pass; at least one record always stays.
        # Bookkeeping over the sections that lose records only (the same integers as counting
        # every record's section, which a removal of a few records does not need)
        S = len(rec.sec_count)
        sd = np.searchsorted(sec_start, drop, side="right") - 1  # section of each dropped record
        kept = rec.sec_count - np.bincount(sd, minlength=S)
        # restore: never empty a section of material here (a section of zero-length records
        # only, e.g. a lone abutment marker, carries no area and may go)
        emptied = np.unique(sd[(kept[sd] == 0) & (rec.sec_count[sd] > 0)])
        if len(emptied):
            lost = np.zeros(S, bool)
            lost[emptied[_section_areas(rec, emptied, sec_start) > 0]] = True
            back = lost[sd]
            drop, sd = drop[~back], sd[~back]
        dropped_first = np.zeros(S, bool)
        dropped_first[sd[drop == sec_start[sd]]] = True
        new_count = rec.sec_count - np.bincount(sd, minlength=S)
        new_col0 = np.where(dropped_first, rec.sec_col0 + 1, rec.sec_col0)
        info["cycle_records_removed"] += len(drop)
        del order, starts, sizes
        touched = np.unique(sd)
        # in place: the caller's records are these (no second set of records is allocated)
        rec = rec.remove(drop, new_col0, new_count)
        key = compact(key, drop)  # = _point_ids of the remaining records
        _dilate(rec, touched)
        groups = drop_from_groups(groups, drop)  # = group_points(key), without a sort
    else:  # out of passes: count the points still cyclic (left to the z-ordering, reported there)
        info["cycle_unresolved"] = count_cyclic(rec, Oz, ny, groups=groups)
    info["groups"] = (key, groups)
    return rec, info


def count_cyclic(rec: Records, Oz, ny: int, groups=None) -> int:
    """Number of grid points with an O^(z) cycle through a record of positive length.

    ``groups``: :func:`~.zorder.group_points` of the records' grid point ids, if known.
    """
    if groups is None:
        groups = group_points(_point_ids(rec, ny))
    n = 0
    for _k, I in _candidate_rows(rec, Oz, groups):
        T = rec.tow[I]
        cyc = on_cycle(Oz[T[:, :, None], T[:, None, :]] == 1)
        n += int((cyc & ((rec.zhi[I] - rec.zlo[I]) > Z_TOL)).any(axis=1).sum())
    return n
