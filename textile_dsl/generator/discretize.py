"""Step 2: discretise elliptical sections into z-intervals at grid points (Eq. 5, Fig. 5, Appendix A).

A section (centroid xi, z; area A; aspect ar = width/height; orientation theta) is the
ellipse with semi-axes ``a = w/2`` along the tow normal n and ``b = h/2`` along z
(``h = sqrt(4 A / (pi ar))``, ``w = ar h``), rotated by theta about the tow axis
(positive theta lifts the +n end).  In the tow's perpendicular plane, with u the
distance along n from the centroid, its vertical chord is

    c(u) = 2 H sqrt(1 - (u/U)^2),  U = sqrt(a^2 cos^2 theta + b^2 sin^2 theta),  H = a b / U,

centred on the line ``z = z_c + k u`` (k = sin cos (1/b^2 - 1/a^2) / (sin^2/a^2 + cos^2/b^2)).
On the grid plane of the section a cross-axis distance dy is ``u = nperp dy``.

Area-conserving discretisation (Appendix A).  Grid point j stands for the strip
``[j dc, (j+1) dc]`` of the cross axis.  The section occupies every point whose strip the
ellipse reaches; this is exactly Appendix A's rule (1): the last point is kept, and the
section extended to the next point, whenever the ellipse's extremum is nearer that
next point than half a spacing beyond the last point inside.  The interval at point j is
centred on the chord midline at the point (clamped to |u| <= U) with length equal to the
mean chord over the strip, ``(G(u2) - G(u1)) / (u2 - u1)``, ``G`` the exact antiderivative
of c; finally (rule 2) the lengths of each section are rescaled so that its discrete area
``nperp * dc * sum(zhi - zlo)`` equals A exactly (sections cut by the specimen edge keep
the area of their part inside).  Storage is sparse: one record per (tow, grid point).

Notes
-----
O(total occupied points), fully vectorised over sections.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from textile_dsl._util import segment_ids, segment_offsets
from textile_dsl.errors import LimitError
from textile_dsl.generator.grid import Grid
from textile_dsl.generator.trial import Sections
from textile_dsl.geometry import ellipse_height

__all__ = ["Records", "compact", "discretize", "ellipse_geometry", "COMPACT_MAX", "MAX_RECORDS"]

#: refuse specimens with more records than this before allocating them (the pipeline's peak
#: memory is about 250 bytes per record: 2.6 M records, 650 MB for a 100 x 100 mm angle interlock)
MAX_RECORDS = 40_000_000
#: records per block of the per-record arithmetic (bounds its temporaries)
_BLOCK = 1 << 18
#: at most this many removals are compacted within the buffers (ours: above a few dozen, the
#: per-run loop of :func:`compact` costs more time than one boolean gather into a new array)
COMPACT_MAX = 64


@dataclass
class Records:
    """Sparse occupancy of all tows plus the section table that indexes it.

    Records are grouped by section (contiguous), and within a section sorted by the
    cross-axis index ``col``.  Section k owns records ``start[k] : start[k]+count[k]``,
    covering columns ``col0[k] .. col0[k]+count[k]-1`` without holes.
    ``sec_area`` is the target (perpendicular) area of each section (mm^2), ``sec_dc`` the grid
    spacing across it (dy for axis-0 tows, dx for axis-1 tows).
    """

    tow: np.ndarray  # int32 (R,)
    i: np.ndarray  # int32 (R,)
    j: np.ndarray  # int32 (R,)
    zlo: np.ndarray  # float64 (R,)
    zhi: np.ndarray  # float64 (R,)
    sec_tow: np.ndarray  # int32 (S,)
    sec_row: np.ndarray  # int32 (S,)
    sec_axis: np.ndarray  # int8 (S,)
    sec_col0: np.ndarray  # int64 (S,)
    sec_count: np.ndarray  # int64 (S,)
    sec_nperp: np.ndarray  # float64 (S,)
    sec_area: np.ndarray  # float64 (S,)
    sec_dc: np.ndarray  # float64 (S,): cross spacing per section

    @property
    def sec_start(self) -> np.ndarray:
        out = np.zeros(len(self.sec_count), dtype=np.int64)
        np.cumsum(self.sec_count[:-1], out=out[1:])
        return out

    @property
    def rec_sec(self) -> np.ndarray:
        """Section index of every record."""
        return segment_ids(self.sec_count)

    def col(self, sec_of_rec: np.ndarray | None = None) -> np.ndarray:
        """Cross-axis index of every record (j for axis-0 tows, i for axis-1 tows)."""
        s = self.rec_sec if sec_of_rec is None else sec_of_rec
        return np.where(self.sec_axis[s] == 0, self.j, self.i)

    def section_area(self) -> np.ndarray:
        """Current discrete perpendicular area of each section: nperp * dc * sum(zhi - zlo)."""
        t = self.zhi - self.zlo
        start = self.sec_start
        out = np.zeros(len(self.sec_count))
        nz = self.sec_count > 0
        if len(t):
            out[nz] = np.add.reduceat(t, start[nz])
        return out * self.sec_dc * self.sec_nperp

    def copy(self) -> Records:
        r = Records(
            *(
                getattr(self, f).copy()
                for f in (
                    "tow",
                    "i",
                    "j",
                    "zlo",
                    "zhi",
                    "sec_tow",
                    "sec_row",
                    "sec_axis",
                    "sec_col0",
                    "sec_count",
                    "sec_nperp",
                    "sec_area",
                    "sec_dc",
                )
            )
        )
        return r

    def subset(self, keep: np.ndarray, sec_col0: np.ndarray, sec_count: np.ndarray) -> Records:
        """Records where ``keep`` is true, with the given new section extents."""
        r = Records(
            self.tow[keep],
            self.i[keep],
            self.j[keep],
            self.zlo[keep],
            self.zhi[keep],
            self.sec_tow,
            self.sec_row,
            self.sec_axis,
            sec_col0,
            sec_count,
            self.sec_nperp,
            self.sec_area,
            self.sec_dc,
        )
        return r

    def remove(self, drop: np.ndarray, sec_col0: np.ndarray, sec_count: np.ndarray) -> Records:
        """Remove the records ``drop`` (sorted, distinct indices) in place; new section extents.

        Each record array is compacted within its own buffer (:func:`compact`) and replaced by a
        view of its first ``R - len(drop)`` elements: no second set of records is allocated, so
        holders of this object see the new records too.  The values are those of
        ``subset(keep, ...)`` with ``keep`` false at ``drop``.  Returns ``self``.
        """
        for f in ("tow", "i", "j", "zlo", "zhi"):
            setattr(self, f, compact(getattr(self, f), drop))
        self.sec_col0 = sec_col0
        self.sec_count = sec_count
        return self


def compact(a: np.ndarray, drop: np.ndarray) -> np.ndarray:
    """Remove the elements ``drop`` (sorted, distinct indices) of the 1-d ``a`` in place.

    The kept elements are moved down within ``a``'s buffer, in order, in chunks of ``_BLOCK``
    (bounded temporaries); returns the view ``a[: len(a) - len(drop)]``.  O(len(a) - drop[0])
    element moves; above ``COMPACT_MAX`` removals, one boolean gather into a new array instead.
    """
    n, m = len(a), len(drop)
    if m == 0:
        return a
    if m > COMPACT_MAX:
        keep = np.ones(n, bool)
        keep[drop] = False
        return a[keep]
    ends = np.append(drop, n).tolist()
    for t in range(m):  # the kept run after drop[t] moves down by t + 1
        for c0 in range(ends[t] + 1, ends[t + 1], _BLOCK):
            c1 = min(c0 + _BLOCK, ends[t + 1])
            a[c0 - t - 1 : c1 - t - 1] = a[c0:c1]  # overlapping: numpy copies as if via a temporary
    return a[: n - m]


def ellipse_geometry(area, aspect, angle_deg):
    """(U, H, k): perpendicular half-extent, half chord at the centre, midline slope."""
    h = ellipse_height(area, aspect)
    a = 0.5 * aspect * h
    b = 0.5 * h
    th = np.deg2rad(angle_deg)
    c, s = np.cos(th), np.sin(th)
    U = np.sqrt((a * c) ** 2 + (b * s) ** 2)
    H = a * b / U
    A2 = s * s / (a * a) + c * c / (b * b)
    k = s * c * (1.0 / (b * b) - 1.0 / (a * a)) / A2
    return U, H, k


def _G(u, U, H):
    t = np.clip(u / U, -1.0, 1.0)
    return H * U * (t * np.sqrt(1.0 - t * t) + np.arcsin(t))


def discretize(sec: Sections, grid: Grid, n_tows: int) -> Records:
    """Turn trial sections into sparse z-interval records (see module docstring)."""
    xi, zc, area, aspect, angle = sec.values
    U, H, k = ellipse_geometry(area, aspect, angle)
    axis = sec.axis
    dc = np.where(axis == 0, grid.dy, grid.dx)
    nc = np.where(axis == 0, grid.ny, grid.nx)
    half = U / sec.nperp
    lo = (sec.centre - half) / dc
    hi = (sec.centre + half) / dc
    col0 = np.floor(lo).astype(np.int64)
    col1 = np.ceil(hi).astype(np.int64) - 1
    col1 = np.maximum(col1, col0)  # a section always reaches the strip of its centre
    clipped = (col0 < 0) | (col1 > nc - 1)
    col0 = np.maximum(col0, 0)
    col1 = np.minimum(col1, nc - 1)
    count = np.maximum(col1 - col0 + 1, 0)
    S = len(count)
    start = np.zeros(S, dtype=np.int64)
    np.cumsum(count[:-1], out=start[1:])
    R = int(count.sum())
    if R > MAX_RECORDS:
        raise LimitError(
            f"the specimen would have {R:,} occupied (tow, grid point) records; the limit is "
            f"{MAX_RECORDS:,} (about {MAX_RECORDS * 250 / 1e9:.0f} GB of working memory): use a "
            "coarser grid spacing or a smaller specimen"
        )
    # per-record work in blocks of whole sections: the float temporaries stay small (element-wise,
    # so the same bits as over all records at once); only thick, mid and the int32 columns are full
    thick = np.empty(R)
    mid = np.empty(R)
    tow = np.empty(R, np.int32)
    ii = np.empty(R, np.int32)
    jj = np.empty(R, np.int32)
    s0 = 0
    while s0 < S:
        s1 = max(int(np.searchsorted(start, start[s0] + _BLOCK, side="left")), s0 + 1)
        cnt_b = count[s0:s1]
        r0 = int(start[s0])
        r1 = r0 + int(cnt_b.sum())
        rs = segment_ids(cnt_b) + s0
        col = segment_offsets(cnt_b) + col0[rs]
        npr = sec.nperp[rs]
        dcr = dc[rs]
        u1 = (col * dcr - sec.centre[rs]) * npr
        u2 = u1 + dcr * npr
        Ur, Hr = U[rs], H[rs]
        thick[r0:r1] = (_G(u2, Ur, Hr) - _G(u1, Ur, Hr)) / (u2 - u1)
        um = np.clip(0.5 * (u1 + u2), -Ur, Ur)
        mid[r0:r1] = zc[rs] + k[rs] * um
        rows = sec.row[rs].astype(np.int32)
        col = col.astype(np.int32)
        ax0 = axis[rs] == 0
        tow[r0:r1] = sec.tow[rs]
        ii[r0:r1] = np.where(ax0, rows, col)
        jj[r0:r1] = np.where(ax0, col, rows)
        s0 = s1
    # rule (2): rescale so that the discrete area is exactly A (unclipped sections)
    disc = np.zeros(S)
    nz = count > 0
    if R:
        disc[nz] = np.add.reduceat(thick, start[nz]) * dc[nz] * sec.nperp[nz]
    scale = np.ones(S)
    ok = nz & ~clipped & (disc > 0)
    scale[ok] = area[ok] / disc[ok]
    thick *= np.repeat(scale, count)  # thick * scale[rs]
    target = np.where(ok, area, disc * scale)
    thick *= 0.5  # half the length: zlo = mid - 0.5 * thick, zhi = mid + 0.5 * thick
    zlo = mid - thick
    zhi = np.add(mid, thick, out=mid)
    del thick
    rec = Records(
        tow=tow,
        i=ii,
        j=jj,
        zlo=zlo,
        zhi=zhi,
        sec_tow=sec.tow.astype(np.int32),
        sec_row=sec.row.astype(np.int32),
        sec_axis=axis.astype(np.int8),
        sec_col0=col0,
        sec_count=count,
        sec_nperp=sec.nperp.astype(float),
        sec_area=target,
        sec_dc=dc,
    )
    return rec
