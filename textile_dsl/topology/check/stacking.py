"""Rule 2, ``"stacking"``: at every point where three or more nominal tow footprints overlap, the tows
can be stacked.

The nominal footprints (width ``2 sqrt(A ar / pi)`` around the wavy centreline) are rasterised
on a grid (:func:`~textile_dsl.topology.check.nominal.grid_spacing`).  At each grid point covered
by three or more tows the pairwise orderings O^(z) (Eq. 1) among them, edge m -> n when
``O^(z)[m, n] = +1``, must form a directed acyclic graph.  Sets with a cycle are found with
:func:`textile_dsl.topology.cycles.on_cycle` (the test the generator also uses); one cycle of each,
with its tows in order, is then extracted with networkx for the message, and each cycle is
reported once, at the mean location of the grid points where its tows overlap.
"""

from __future__ import annotations

import numpy as np

from textile_dsl.topology.check.nominal import NominalTows, footprints, grid_spacing
from textile_dsl.topology.check.report import CheckReport, Finding
from textile_dsl.topology.cycles import on_cycle, unique_rows

__all__ = ["check_stacking"]


def check_stacking(T: NominalTows, report: CheckReport, spacing: float | None) -> None:
    """Rule ``"stacking"``: no O^(z) cycle among the tows whose footprints share a grid point.

    Notes
    -----
    O(occupied grid points), plus O(B c^3 log c) for the B distinct sets of c tows.
    """
    t = T.t
    if t.n_tows < 3:
        report.checked["stacking sets"] = 0
        return
    h = grid_spacing(T, spacing)
    x, y, tw, ii, jj = footprints(T, h)
    key = ii * len(y) + jj
    # one stable sort of a single int64 key: the order of lexsort((tw, key)), as 0 <= tw < n_tows
    order = np.argsort(key * t.n_tows + tw, kind="stable")
    key, tw = key[order], tw[order]
    # groups of the sorted key (what np.unique(key, return_index, return_counts) gives, without its sort)
    brk = np.empty(len(key), bool)
    brk[:1] = True
    np.not_equal(key[1:], key[:-1], out=brk[1:])
    start = np.flatnonzero(brk)
    pts = key[start]
    cnt = np.diff(np.append(start, len(key)))
    sel = cnt >= 3
    pts, start, cnt = pts[sel], start[sel], cnt[sel]
    n_sets = 0
    seen: set[frozenset[int]] = set()
    for c in np.flatnonzero(np.bincount(cnt)):  # np.unique(cnt) of counts >= 3, without a sort
        # all multiply covered points with c tows: an (P, c) table of sorted tow indices
        rows = cnt == c
        P = start[rows][:, None] + np.arange(c)[None, :]
        sets, inverse = unique_rows(tw[P], t.n_tows)
        n_sets += len(sets)
        above = np.asarray(t.oz_pairs(sets[:, :, None], sets[:, None, :])) > 0
        cyclic = on_cycle(above).any(axis=1)
        for u in np.nonzero(cyclic)[0]:
            import networkx as nx  # only to name a cycle that was found (import costs ~0.15 s)

            S = sets[u]
            G = nx.DiGraph()
            G.add_nodes_from(S.tolist())
            ea, eb = np.nonzero(above[u])
            G.add_edges_from(zip(S[ea].tolist(), S[eb].tolist()))
            cyc = [e[0] for e in nx.find_cycle(G)]
            fs = frozenset(cyc)
            if fs in seen:
                continue
            seen.add(fs)
            pk = pts[rows][inverse == u]
            where = np.stack([x[pk // len(y)], y[pk % len(y)]], axis=1)
            cx, cy = where.mean(axis=0)
            names = tuple(str(t.tow_names[v]) for v in cyc)
            chain = " over ".join(names + (names[0],))
            report.add(
                Finding(
                    "stacking",
                    "error",
                    f"tows {', '.join(names)} overlap near ({cx:.3f}, {cy:.3f}) mm ({len(where)} grid points of "
                    f"{h:.3g} mm) but their O^(z) orderings form a cycle: {chain}",
                    names,
                    [(float(cx), float(cy))],
                    {"points": [tuple(map(float, w)) for w in where], "grid": h},
                )
            )
    report.checked["stacking sets"] = n_sets
