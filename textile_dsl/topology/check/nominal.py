"""The nominal tows of a topology, evaluated in arrays for the checker's rules.

A tow's nominal centreline is ``p(s) = s d + (rho + xi(s - phase)) n``, its section the ellipse
of the genus' systematic area and aspect, at height ``z(s - phase)`` (no stochastic part); the
systematic curves are the file's targets (``Genus.target_profile``), which differ from the
generator's only in a calibrated file.
:class:`NominalTows` evaluates these for arrays of tows and along-tow coordinates;
:func:`footprints` rasterises the tows' widths on a grid for the rules that look at grid points
(stacking, sections).
"""

from __future__ import annotations

import numpy as np

from textile_dsl._util import segment_ids, segment_offsets
from textile_dsl.geometry import ellipse_width, genus_frame, line_extent
from textile_dsl.language.model import Profile
from textile_dsl.topology.compiler import genus_profile
from textile_dsl.topology.topology import Topology

__all__ = ["NominalTows", "footprints", "grid_spacing", "GRID_POINT_LIMIT"]

#: the stacking grid is coarsened so that it never has more points than this
GRID_POINT_LIMIT = 4_000_000


class NominalTows:
    """Vectorised evaluation of the nominal tows of a topology.

    Parameters
    ----------
    topo : Topology
        ``meta.tow_s_range`` is used when present (a compiled topology), else the along-tow
        extents are recomputed (a hand-made one).

    Examples
    --------
    >>> import textile_dsl
    >>> T = NominalTows(textile_dsl.compile(textile_dsl.load("plain_weave"), cells=(1, 1)))
    >>> T.point(np.array([0]), np.array([0.0])).tolist()  # warp1 enters the specimen at x = 0
    [[0.0, 1.0]]
    """

    def __init__(self, topo: Topology):
        self.t = topo
        self.arch = topo.architecture
        self.genera = list(self.arch.genera)
        # the architecture as the file describes it: its target curves where it gives the generator
        # other (calibrated) input curves, which may sit inside a neighbour by what the corrections
        # push them out (docs/language.md, "Targets and generator inputs")
        self.prof: list[dict[str, Profile]] = [
            {v: g.target_profiles.get(v) or genus_profile(g, v) for v in ("xi", "z", "area", "aspect")}
            for g in self.genera
        ]
        s_range = topo.meta.tow_s_range
        if s_range is None:  # a hand-made topology: recompute the along-tow extents
            s_range = np.zeros((topo.n_tows, 2))
            for m in range(topo.n_tows):
                fr = genus_frame(self.genera[int(topo.genus[m])].direction)
                a, b = line_extent(fr, np.array([topo.tow_offset[m]]), topo.size)
                s_range[m] = (a[0], b[0])
        self.s_range: np.ndarray = s_range

    def var(self, variable: str, m: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Profile ``variable`` of tows ``m`` at along-tow coordinates ``s`` (broadcast).

        Notes
        -----
        O(size of the broadcast) per genus present.
        """
        return self.vars((variable,), m, s)[0]

    def vars(self, variables: tuple[str, ...], m: np.ndarray, s: np.ndarray) -> list[np.ndarray]:
        """``[self.var(v, m, s) for v in variables]``, selecting each genus' samples once for all.

        Notes
        -----
        O(size of the broadcast x variables) per genus present.
        """
        m, s = np.broadcast_arrays(np.asarray(m), np.asarray(s, float))
        g = self.t.genus[m]
        present = np.flatnonzero(np.bincount(g.ravel()))  # np.unique(g) of genus indices >= 0
        if len(present) == 1:  # one genus (a tow, a pair side): no selection to make
            local = s - self.t.tow_phase[m]
            return [
                np.asarray(self.prof[int(present[0])][v](local), float).reshape(s.shape) for v in variables
            ]
        outs = [np.zeros(s.shape) for _ in variables]
        for gi in present:
            sel = g == gi
            local = s[sel] - self.t.tow_phase[m[sel]]
            for out, v in zip(outs, variables):
                out[sel] = self.prof[gi][v](local)
        return outs

    def point(self, m: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Centreline points (..., 2) including xi."""
        m, s = np.broadcast_arrays(np.asarray(m), np.asarray(s, float))
        r = self.t.tow_offset[m] + self.var("xi", m, s)
        return s[..., None] * self.t.tow_direction[m] + r[..., None] * self.t.tow_normal[m]

    def along(self, m: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Along-tow coordinate ``p . d`` of points ``p`` (..., 2) for tows ``m``."""
        return np.einsum("...i,...i->...", p, self.t.tow_direction[m])

    def xi_max(self, gi: int) -> float:
        """max |xi| of genus ``gi``'s systematic waviness."""
        return float(np.max(np.abs([v for _, v in self.prof[gi]["xi"].points])))

    def xi_constant(self, gi: int) -> bool:
        """Whether genus ``gi`` has no in-plane waviness (a constant xi)."""
        return self.prof[gi]["xi"].is_constant

    def ds(self, gis: tuple[int, ...]) -> float:
        """Sampling step: a quarter of the finest xi knot spacing, at most 0.05 mm."""
        step = 0.05
        for gi in gis:
            p = self.prof[gi]["xi"]
            if len(p.points) > 1:
                s = np.array([q for q, _ in p.points])
                gaps = np.diff(np.concatenate([s, [s[0] + p.period]]))
                step = min(step, float(gaps.min()) / 4.0)
        return max(step, 1e-3)


def grid_spacing(T: NominalTows, spacing: float | None) -> float:
    """Spacing of the grid the grid-point rules use: ``spacing``, or an eighth of the narrowest
    nominal tow width, coarsened to at most :data:`GRID_POINT_LIMIT` points."""
    t = T.t
    wmin = min(
        float(ellipse_width(min(v for _, v in p["area"].points), max(v for _, v in p["aspect"].points)))
        for p in T.prof
    )
    h = spacing or max(wmin / 8.0, 1e-3)
    npts = (t.size[0] / h) * (t.size[1] / h)
    if npts > GRID_POINT_LIMIT:
        h *= float(np.sqrt(npts / GRID_POINT_LIMIT))
    return h


def footprints(T: NominalTows, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nominal footprints on a grid of spacing ``h``: ``(x, y, tow, i, j)``, the grid's
    coordinates and the (tow, i, j) of every covered grid point.

    Notes
    -----
    O(covered grid points), one Python iteration per tow.
    """
    t = T.t
    Lx, Ly = t.size
    x = np.arange(h / 2, Lx, h)
    y = np.arange(h / 2, Ly, h)
    # the grid lines each tow marches over; the centreline and width are then solved for the lines
    # of all tows at once, in tow order (per tow, 960 profile calls cost ~0.05 s on a 96 mm panel)
    first, count = np.zeros(t.n_tows, np.int64), np.zeros(t.n_tows, np.int64)
    for m in range(t.n_tows):
        axis = int(t.tow_axis[m])
        d, n = t.tow_direction[m], t.tow_normal[m]
        march = x if axis == 0 else y
        s0, s1 = T.s_range[m]
        # marching coordinate range of the segment
        c0, c1 = sorted((s0 * d[axis] + t.tow_offset[m] * n[axis], s1 * d[axis] + t.tow_offset[m] * n[axis]))
        i0, i1 = np.searchsorted(march, c0 - h), np.searchsorted(march, c1 + h)
        first[m], count[m] = i0, max(int(i1 - i0), 0)
    if not count.any():
        z = np.zeros(0, np.int64)
        return x, y, z, z, z
    mm = np.repeat(np.arange(t.n_tows), count)
    qi = np.repeat(first, count) + segment_offsets(count)  # index of the grid line marched over
    on_x: np.ndarray = np.asarray(t.tow_axis, np.int64)[mm] == 0
    q = np.where(on_x, x[np.minimum(qi, len(x) - 1)], y[np.minimum(qi, len(y) - 1)])
    d_axis = np.where(on_x, t.tow_direction[mm, 0], t.tow_direction[mm, 1])
    n_axis = np.where(on_x, t.tow_normal[mm, 0], t.tow_normal[mm, 1])
    d_other = np.where(on_x, t.tow_direction[mm, 1], t.tow_direction[mm, 0])
    n_other = np.where(on_x, t.tow_normal[mm, 1], t.tow_normal[mm, 0])
    rho = t.tow_offset[mm]
    xi = np.zeros(len(q))
    for _ in range(4):  # solve s d_axis + (rho + xi(s)) n_axis = q
        s = (q - (rho + xi) * n_axis) / d_axis
        xi = T.var("xi", mm, s)
    centre = s * d_other + (rho + xi) * n_other
    half = 0.5 * ellipse_width(*T.vars(("area", "aspect"), mm, s)) / np.abs(n_other)
    lo, hi = np.empty(len(q), np.int64), np.empty(len(q), np.int64)
    for other, sel in ((y, on_x), (x, ~on_x)):
        lo[sel] = np.searchsorted(other, (centre - half)[sel], side="left")
        hi[sel] = np.searchsorted(other, (centre + half)[sel], side="right")
    cnt = np.maximum(hi - lo, 0)
    # the covered points, tow by tow (as many at once as the output holds, no bigger temporaries)
    tows, ii, jj = [], [], []
    for m, a, b in zip(range(t.n_tows), np.cumsum(count) - count, np.cumsum(count)):
        if a == b:
            continue
        c = cnt[a:b]
        tows.append(np.full(int(c.sum()), m, np.int64))
        ia = first[m] + segment_ids(c)
        ib = np.repeat(lo[a:b], c) + segment_offsets(c)
        ii.append(ia if on_x[a] else ib)
        jj.append(ib if on_x[a] else ia)
    return x, y, np.concatenate(tows), np.concatenate(ii), np.concatenate(jj)
