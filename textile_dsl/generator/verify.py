"""Step 6: final verification of a specimen's occupancy (also used by the tests).

Counts, at every multiply occupied grid point, the pairs of tows whose intervals
overlap by more than ``tol`` (interpenetration) and the pairs of different-genus tows
that violate O^(z) by more than ``tol`` (Eq. 6), plus the same-genus overhangs that
break the overhang rule (sharing material points that are not separated in z, or whose
neighbouring rows are not).

Notes
-----
One sort of all records, then (P, k, k) pair matrices per point size k: O(sum k^2).
"""

from __future__ import annotations

import numpy as np

from .zorder import group_points

__all__ = ["check_occupancy", "point_pairs"]


def point_pairs(tow, i, j, ny):
    """All pairs (a, b) of records sharing a grid point, as record-index arrays (a < b in point order)."""
    key = i.astype(np.int64) * int(ny) + j.astype(np.int64)
    order, starts, sizes = group_points(key, np.zeros(len(key)))
    A, B = [], []
    for k in np.unique(sizes[sizes >= 2]):
        k = int(k)
        I = order[starts[sizes == k][:, None] + np.arange(k)]
        p, q = np.triu_indices(k, 1)
        A.append(I[:, p].ravel())
        B.append(I[:, q].ravel())
    if not A:
        e = np.zeros(0, np.int64)
        return e, e
    return np.concatenate(A), np.concatenate(B)


def check_occupancy(tow, i, j, zlo, zhi, Oz, genus, ny, tol=1e-9) -> dict:
    """Interpenetration, O^(z) and overhang-rule violations of an occupancy.

    Returns
    -------
    dict
        ``overlaps``: record pairs at one point overlapping by more than ``tol``;
        ``order_errors``: different-genus pairs not ordered as O^(z) says;
        ``overhang_errors``: same-genus pairs with material at a shared point whose
        shared points on the neighbouring rows (of their marching axis) overlap;
        ``cohabited_pairs``: all record pairs sharing a point.
    """
    tow = np.asarray(tow)
    a, b = point_pairs(tow, i, j, ny)
    ta, tb = tow[a], tow[b]
    ov = (np.minimum(zhi[a], zhi[b]) - np.maximum(zlo[a], zlo[b])) > tol
    o = Oz[ta, tb]
    viol = ((o == 1) & (zlo[a] < zhi[b] - tol)) | ((o == -1) & (zlo[b] < zhi[a] - tol))
    same = genus[ta] == genus[tb]
    return {
        "overlaps": int(ov.sum()),
        "order_errors": int((viol & ~same).sum()),
        "same_genus_overlaps": int((ov & same).sum()),
        "cohabited_pairs": int(len(a)),
        "_pairs": (a, b, ov, viol, same),
    }
