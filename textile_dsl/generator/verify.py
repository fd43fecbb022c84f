"""Step 6: final verification of a specimen's occupancy (also used by the tests).

Counts, at every multiply occupied grid point, the pairs of tows whose intervals
overlap by more than ``tol`` (interpenetration: each starts more than ``tol`` below the
other's top, so a zero-length record strictly inside another tow's interval counts) and the
pairs that violate O^(z) by more than ``tol`` (Eq. 6), and the same-genus pairs that overlap.
Every record is checked, zero-length ones included (abutment markers, sections squeezed to a
point): a record is its tow's boundary at the point and may not contradict O^(z).

With ``pairs=False`` (what the generator asks) only the counts are made: the pairs of each
point size k are taken in blocks of points from (P, k) tables of the points' records, so neither
a table of all pairs nor its per-pair gathers from the full record arrays are built.

Notes
-----
One grouping of all records (the caller's, or one sort), then O(sum k^2) pair tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from textile_dsl.generator.zorder import group_points, size_classes
from textile_dsl.geometry import Z_TOL

__all__ = ["check_occupancy", "point_pairs", "OccupancyCheck", "PairFlags"]

#: points per block of the counting pass (bounds its (k, P) temporaries)
_BLOCK = 65536


@dataclass(frozen=True)
class PairFlags:
    """The record pairs sharing a grid point and what :func:`check_occupancy` found for each.

    Attributes
    ----------
    a, b : ndarray of int64, (P,)
        Record indices of the two records of each pair.
    overlapping : ndarray of bool, (P,)
        Their intervals overlap by more than the tolerance.
    order_violation : ndarray of bool, (P,)
        They are not ordered as O^(z) says (whatever their lengths, zero included).
    same_genus : ndarray of bool, (P,)
        The two tows are of one genus.
    """

    a: np.ndarray
    b: np.ndarray
    overlapping: np.ndarray
    order_violation: np.ndarray
    same_genus: np.ndarray


@dataclass(frozen=True)
class OccupancyCheck:
    """Result of :func:`check_occupancy`.

    Attributes
    ----------
    overlaps : int
        Record pairs at one point overlapping by more than ``tol`` (a zero-length record strictly
        inside another's interval included).
    order_errors : int
        Pairs (of any genera and lengths, zero included) not ordered as O^(z) says.
    zero_length_errors : int
        Of the overlapping or misordered pairs, those with a zero-length record (the pairs the
        exemption of zero-length records used to hide).
    same_genus_overlaps : int
        The overlapping pairs of same-genus tows.
    cohabited_pairs : int
        All record pairs sharing a point.
    pairs : PairFlags or None
        The pairs themselves, with their flags (None when not asked for).
    """

    overlaps: int
    order_errors: int
    same_genus_overlaps: int
    zero_length_errors: int
    cohabited_pairs: int
    pairs: PairFlags | None


def point_pairs(tow, i, j, ny, groups=None):
    """All pairs (a, b) of records sharing a grid point, as record-index arrays."""
    if groups is None:
        key = np.asarray(i).astype(np.int64) * int(ny) + np.asarray(j).astype(np.int64)
        groups = group_points(key)
    order, starts, sizes = groups
    A, B = [], []
    for k, I in size_classes(order, starts, sizes):
        p, q = np.triu_indices(k, 1)
        A.append(I[:, p].ravel())
        B.append(I[:, q].ravel())
    if not A:
        e = np.zeros(0, np.int64)
        return e, e
    return np.concatenate(A), np.concatenate(B)


def _pair_flags(lo_a, hi_a, lo_b, hi_b, o, tol):
    """The rule of :func:`check_occupancy` for pairs (a, b): (overlapping, order violation).

    ``o`` is O^(z)[tow of a, tow of b]; the arrays are of one shape.
    """
    a_below = lo_a < hi_b - tol  # a starts below b's top
    b_below = lo_b < hi_a - tol
    ov = a_below & b_below
    viol = ((o == 1) & a_below) | ((o == -1) & b_below)
    return ov, viol


def _counts(tow, zlo, zhi, Oz, genus, groups, tol):
    """(overlaps, order_errors, same_genus_overlaps, zero_length_errors, pairs) of the grouping.

    The records of the points of each size k, in blocks, as (k, P) tables (one row per member):
    each of the k (k - 1) / 2 member pairs is then a pair of contiguous rows.  A dense O^(z) is
    read through its flat index; the genus and zero-length tests are made for pairs in error only.
    """
    order, starts, sizes = groups
    n_ov = n_viol = n_same = n_zero = n_pairs = 0
    dense = isinstance(Oz, np.ndarray)
    flat = Oz.ravel() if dense else np.zeros(0, np.int8)
    nt = Oz.shape[1] if dense else 0
    present = np.flatnonzero(np.bincount(sizes)) if len(sizes) else np.zeros(0, np.intp)
    for k in present[present >= 2].tolist():  # the point sizes that occur, without a sort
        st_k = starts[sizes == k]
        n_pairs += len(st_k) * k * (k - 1) // 2
        for b0 in range(0, len(st_k), _BLOCK):
            I = order[np.arange(k, dtype=starts.dtype)[:, None] + st_k[None, b0 : b0 + _BLOCK]]
            lo, hi, T = zlo[I], zhi[I], tow[I]
            Tn = T.astype(np.intp) * nt  # row offsets into the flat O^(z) (unused if not dense)
            for a in range(k):
                for b in range(a + 1, k):
                    o = flat[Tn[a] + T[b]] if dense else Oz[T[a], T[b]]
                    ov, viol = _pair_flags(lo[a], hi[a], lo[b], hi[b], o, tol)
                    c_ov, c_viol = int(np.count_nonzero(ov)), int(np.count_nonzero(viol))
                    if c_ov or c_viol:  # (the common case, no error, needs no more)
                        n_ov += c_ov
                        n_viol += c_viol
                        n_same += int(np.count_nonzero(ov & (genus[T[a]] == genus[T[b]])))
                        zero = ((hi[a] - lo[a]) <= Z_TOL) | ((hi[b] - lo[b]) <= Z_TOL)
                        n_zero += int(np.count_nonzero((ov | viol) & zero))
    return n_ov, n_viol, n_same, n_zero, n_pairs


def check_occupancy(
    tow, i, j, zlo, zhi, Oz, genus, ny, tol=1e-9, groups=None, pairs: bool = True
) -> OccupancyCheck:
    """Interpenetration, O^(z) and overhang-rule violations of an occupancy.

    Parameters
    ----------
    tow, i, j : ndarray of int, (R,)
        Tow and grid indices of the records.
    zlo, zhi : ndarray of float, (R,)
        Their intervals (mm).
    Oz : (N_t, N_t) array, or anything indexed ``Oz[m, n]`` with integer arrays
    genus : ndarray of int, (N_t,)
    ny : int
        Grid points along y (the grid point id is ``i * ny + j``).
    tol : float
        Overlap tolerance (mm).
    groups : (order, starts, sizes), optional
        :func:`~.zorder.group_points` of the records' grid point ids, when the caller has it.
    pairs : bool
        Also return the pairs and their flags (default); False gives the counts only, in blocks
        of points, without the full-length pair arrays.

    Returns
    -------
    OccupancyCheck
        The counts (``overlaps``, ``order_errors``, ``same_genus_overlaps``, ``cohabited_pairs``)
        and the flagged pairs (``pairs``, None when ``pairs`` is False).
    """
    tow = np.asarray(tow)
    if not pairs:
        if groups is None:
            key = np.asarray(i).astype(np.int64) * int(ny) + np.asarray(j).astype(np.int64)
            groups = group_points(key)
        n_ov, n_viol, n_same, n_zero, n_pairs = _counts(
            tow, np.asarray(zlo), np.asarray(zhi), Oz, np.asarray(genus), groups, tol
        )
        return OccupancyCheck(
            overlaps=n_ov,
            order_errors=n_viol,
            same_genus_overlaps=n_same,
            zero_length_errors=n_zero,
            cohabited_pairs=n_pairs,
            pairs=None,
        )
    a, b = point_pairs(tow, i, j, ny, groups)
    ta, tb = tow[a], tow[b]
    ov, viol = _pair_flags(zlo[a], zhi[a], zlo[b], zhi[b], Oz[ta, tb], tol)
    same = genus[ta] == genus[tb]
    zero = ((zhi[a] - zlo[a]) <= Z_TOL) | ((zhi[b] - zlo[b]) <= Z_TOL)
    return OccupancyCheck(
        overlaps=int(ov.sum()),
        order_errors=int(viol.sum()),
        same_genus_overlaps=int((ov & same).sum()),
        zero_length_errors=int(((ov | viol) & zero).sum()),
        cohabited_pairs=int(len(a)),
        pairs=PairFlags(a=a, b=b, overlapping=ov, order_violation=viol, same_genus=same),
    )
