"""Cycles of O^(z) among small sets of tows: the one home of the "can these tows be stacked?" test.

O^(z) is a relation between pairs of tows at their crossover; it is not transitive (Sec. 2.1(a)),
so three or more tows sharing a point can be ordered in a cycle that no stacking satisfies.  The
topology checker asks it of the nominal footprints (rule ``"stacking"``), the generator of the
records at each grid point before its z-ordering (:mod:`textile_dsl.generator.cycles`); both give
a batch of (k, k) "above" matrices, one per point (:func:`on_cycle`), or a batch of tow sets
(:func:`cyclic_sets`, which asks :func:`on_cycle` once per distinct set: a specimen has a few
thousand distinct sets of cohabiting tows among its hundreds of thousands of grid points).

Examples
--------
>>> above = np.array([[[0, 1, 0], [0, 0, 1], [1, 0, 0]],   # 0 over 1 over 2 over 0
...                   [[0, 1, 1], [0, 0, 1], [0, 0, 0]]])  # 0 over 1 over 2, 0 over 2
>>> on_cycle(above == 1).tolist()
[[True, True, True], [False, False, False]]
"""

from __future__ import annotations

import numpy as np

__all__ = ["on_cycle", "cyclic_sets", "unique_rows"]


def on_cycle(above: np.ndarray) -> np.ndarray:
    """Members of each set that lie on a directed cycle of the relation ``above``.

    Parameters
    ----------
    above : numpy.ndarray of bool, (P, k, k)
        ``above[p, a, b]``: in set p, member a must be over member b (``O^(z)[a, b] == +1``).

    Returns
    -------
    numpy.ndarray of bool, (P, k)
        True for a member from which a path of ``above`` leads back to itself.  A set can be
        stacked (its graph is acyclic) exactly when its row is all False.

    Notes
    -----
    Transitive closure by repeated boolean squaring: O(P k^3 log k).
    """
    C = np.asarray(above, dtype=bool).copy()
    k = C.shape[1]
    for _ in range(max(1, int(np.ceil(np.log2(max(k, 2))))) + 1):
        Cf = C.astype(np.float32)
        C = C | (np.matmul(Cf, Cf) > 0)
    return np.einsum("pii->pi", C)


def unique_rows(rows: np.ndarray, base: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(rows, axis=0, return_inverse=True)`` for rows of integers in ``[0, base)``.

    When a row fits one int64 as base-``base`` digits (first column most significant, so
    the order of the codes is the rows' lexicographic order), the 1-D unique of the codes
    gives the same sets in the same order, much faster than sorting rows as records.

    Examples
    --------
    >>> rows = np.array([[2, 3], [0, 1], [2, 3], [0, 2]])
    >>> sets, inv = unique_rows(rows, 4)
    >>> sets.tolist(), inv.tolist()
    ([[0, 1], [0, 2], [2, 3]], [2, 0, 2, 1])
    """
    c = rows.shape[1]
    if base < 2 or c * np.log2(base) >= 62:
        sets, inverse = np.unique(rows, axis=0, return_inverse=True)
        return sets, inverse.reshape(-1)
    n = len(rows)
    code = np.zeros(n, np.int64)
    for col in range(c):
        code *= base
        code += rows[:, col]
    # runs of equal consecutive codes (neighbouring grid points mostly hold the same tows): the
    # distinct codes of the runs' first rows, in np.unique's order, first occurrence and inverse
    brk = np.empty(n, bool)
    brk[:1] = True
    np.not_equal(code[1:], code[:-1], out=brk[1:])
    run = np.flatnonzero(brk)
    u, first, inverse = np.unique(code[run], return_index=True, return_inverse=True)
    return rows[run[first]], np.repeat(inverse.reshape(-1), np.diff(np.append(run, n)))


def _sort_rows(T: np.ndarray) -> np.ndarray:
    """``np.sort(T, axis=1)``; for a few columns by a network of column-wise min/max (no per-row sort)."""
    k = T.shape[1]
    if k > 8:
        return np.sort(T, axis=1)
    C = [np.ascontiguousarray(T[:, m]) for m in range(k)]
    for top in range(k - 1, 0, -1):  # bubble network: after each sweep the largest is at the top
        for m in range(top):
            lo = np.minimum(C[m], C[m + 1])
            np.maximum(C[m], C[m + 1], out=C[m + 1])
            C[m] = lo
    return np.stack(C, axis=1)


def cyclic_sets(tows: np.ndarray, Oz, n_tows: int) -> np.ndarray:
    """Which rows of tows hold a directed cycle of O^(z) (``Oz[m, n] == 1``: m over n).

    Parameters
    ----------
    tows : numpy.ndarray of int, (P, k)
        Tow indices in ``[0, n_tows)``, one set per row, in any order within a row.
    Oz : (N_t, N_t) array, or anything indexed ``Oz[m, n]`` with integer arrays
        The O^(z) ordering of the tows.
    n_tows : int
        Number of tows (the base of the row codes).

    Returns
    -------
    numpy.ndarray of bool, (P,)
        ``on_cycle(Oz[T, T] == 1).any(axis=1)`` of every row: True where the set cannot be
        stacked.  Whether a member lies on a cycle depends on the set only, so each distinct set
        is tested once.

    Notes
    -----
    O(P k log k) to sort each row and O(P log P) for the distinct sets, plus O(B k^3 log k) for
    the B distinct sets; no (P, k, k) array.

    Examples
    --------
    >>> Oz = np.array([[0, 1, -1, 1], [-1, 0, 1, 1], [1, -1, 0, 1], [-1, -1, -1, 0]])
    >>> cyclic_sets(np.array([[0, 1, 2], [3, 1, 0], [2, 0, 1]]), Oz, 4).tolist()
    [True, False, True]
    """
    T = np.asarray(tows)
    P = len(T)
    if P == 0 or T.ndim != 2 or T.shape[1] < 2:
        return np.zeros(P, bool)
    sets, inverse = unique_rows(_sort_rows(T), int(n_tows))
    S = sets.astype(np.intp, copy=False)
    above = np.asarray(Oz[S[:, :, None], S[:, None, :]]) == 1
    cyclic = np.asarray(on_cycle(above).any(axis=1))
    return cyclic[inverse]
