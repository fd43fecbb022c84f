"""The torus of a periodic-deviation specimen: which sections are one section, and their neighbours.

A periodic-deviation specimen (``generate(..., periodic=True)``) is one period of a periodic
textile: seen on the torus ``[0, Lx) x [0, Ly)``, a genus' tows are closed loops
(:func:`textile_dsl.generator.trial.periodic_loops`), and section (tow m, marching row r) is the
section at position ``phi`` of loop c.  Two specimen sections with the same (genus, loop, phi)
are one section of the torus cut by a face (translates by a multiple of the cross length: a
bias tow leaving the box through a side face comes back as another specimen tow), and the
section at ``phi +- 1`` is its along-tow neighbour, also across the marching faces.  The
correction steps look their neighbourhoods up here, so that they wrap around the faces
instead of treating them as ends:

- :class:`Torus`: per section, its torus tow (genus, loop), its position and the class id of
  (genus, loop, position);
- :func:`wrap_pairs`: the pairs of same-genus sections of edge retreat that are the same pair
  on successive torus rows (condition (ii) across the marching faces);
- :func:`rescale_cut_sections`: the area rule (Appendix A rule 2) applied to each torus
  section as a whole, over the pieces it is cut into by the faces.

Notes
-----
Everything here is O(S log S + R log R) (sorts of section and record keys), no Python loop
over sections or records.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from textile_dsl._util import segment_ids
from textile_dsl.errors import GeneratorError
from textile_dsl.generator.discretize import Records, discretize
from textile_dsl.generator.grid import Grid
from textile_dsl.generator.trial import Loops, Sections

__all__ = ["Torus", "TorusWrap", "torus_of", "discretize_torus", "side_pairs", "wrap_pairs", "abutment_tows"]


@dataclass(frozen=True)
class Torus:
    """Torus identity of every section of a Records table (module notes).

    ``tow`` is the torus tow (one id per (genus, loop)) of each section, ``pos`` its position on
    the loop, ``length`` the loop's number of sections; ``base[t] + p`` is the class id of
    position p of torus tow t, so ``cls = base[tow] + pos`` and the along-tow neighbour of a
    section on its next row is ``base[tow] + (pos + 1) % length``.
    """

    tow: np.ndarray  # int64 (S,)
    pos: np.ndarray  # int64 (S,)
    length: np.ndarray  # int64 (S,)
    base: np.ndarray  # int64 (T,)
    n_tows: int
    ncol: np.ndarray | None = None  # int64 (S,): columns across each section's grid line
    rho: np.ndarray | None = None  # float (N_t,): each specimen tow's O^(rho) coordinate (mm)
    rho_wrap: np.ndarray | None = None  # float (S,): rho gained by a translate one cross length on
    frame: np.ndarray | None = None  # int64 (S,): cross lengths a section's column frame is moved back

    @property
    def cls(self) -> np.ndarray:
        """Class id (genus, loop, position) of every section."""
        return self.base[self.tow] + self.pos

    def shifted(self, k: int) -> np.ndarray:
        """Class id of the section ``k`` positions further along the loop, per section."""
        return self.base[self.tow] + (self.pos + k) % self.length

    @property
    def n_classes(self) -> int:
        return int(self.base[-1]) if len(self.base) else 0


def torus_of(
    sec_tow: np.ndarray, sec_row: np.ndarray, genus: np.ndarray, loops: Loops, topology=None, grid=None
) -> Torus:
    """The :class:`Torus` of sections (tow, row), from the loops of the trial step.

    ``base`` has one more entry than there are torus tows: ``base[-1]`` is the number of classes.
    With ``topology`` and ``grid`` the fields edge retreat needs across the side faces are set
    (``ncol``, ``rho``, ``rho_wrap``).
    """
    nt = len(loops.loop)
    key = np.asarray(genus, np.int64) * (int(loops.loop.max(initial=0)) + 1) + loops.loop
    ukey, tt_of_tow = np.unique(key, return_inverse=True)
    length_t = np.zeros(len(ukey), np.int64)
    length_t[tt_of_tow] = loops.length
    base = np.zeros(len(ukey) + 1, np.int64)
    np.cumsum(length_t, out=base[1:])
    # position of every (tow, row): the loops give one array per tow, indexed by row
    off = np.zeros(nt + 1, np.int64)
    np.cumsum([len(p) for p in loops.position], out=off[1:])
    allpos = np.concatenate(loops.position) if nt else np.zeros(0, np.int64)
    st = np.asarray(sec_tow, np.int64)
    pos = allpos[off[st] + np.asarray(sec_row, np.int64)]
    tt = tt_of_tow[st].astype(np.int64)
    ncol = rho = rho_wrap = None
    if topology is not None and grid is not None:
        ax = np.asarray(topology.tow_axis, np.int64)[st]
        ncol = np.where(ax == 0, grid.ny, grid.nx).astype(np.int64)
        n = np.asarray(topology.tow_normal, float)[st]
        rho = np.asarray(topology.tow_offset, float)
        rho_wrap = np.where(ax == 0, grid.ly * n[:, 1], grid.lx * n[:, 0])
    return Torus(
        tow=tt,
        pos=pos.astype(np.int64),
        length=length_t[tt],
        base=base,
        n_tows=len(ukey),
        ncol=ncol,
        rho=rho,
        rho_wrap=rho_wrap,
    )


def discretize_torus(sec: Sections, grid: Grid, topology, loops: Loops) -> tuple[Records, Torus]:
    """Step 2 on the torus: every torus section discretised once, whole, its records wrapped.

    Of the specimen sections that are one torus section (same genus, loop and position: a
    section and its translates by the cross length), the first is discretised without clipping
    at the side faces (:func:`~.discretize.discretize` on a grid four times as wide, the section
    moved one cross length in, so nothing is cut and rule (2) gives every section its area A),
    its columns kept unwrapped in its own frame (``sec_col0`` may be negative or the range may
    pass the last column) and its records' grid indices taken modulo the grid.  The other
    sections of the class get no records.  A record keeps the specimen tow that has that point
    inside the box in its own frame, and, where none has (the part of a tow reaching past a side
    face whose translate is not one of the specimen's tows), the tow nearest to having it, so
    that every point of the torus section is in the specimen once.

    Returns
    -------
    Records, Torus
        The records (sections sorted by (tow, row) as from :func:`~.discretize.discretize`) and
        their torus identity.
    """
    genus = np.asarray(topology.genus, np.int64)
    tor = torus_of(sec.tow, sec.row, genus, loops, topology, grid)
    cls = tor.cls
    S = len(cls)
    lc = np.where(sec.axis == 0, grid.ly, grid.lx)
    # one section per class: the one whose centre is nearest to the box (inside if any is), its
    # frame moved back by whole cross lengths so that its centre is inside [0, L)
    out = np.maximum(np.maximum(-sec.centre, sec.centre - lc), 0.0)
    o = np.lexsort((np.arange(S), out, cls))
    first_sorted = np.ones(S, bool)
    first_sorted[1:] = cls[o][1:] != cls[o][:-1]
    _, inv = np.unique(cls, return_inverse=True)
    rep_of_cls = np.empty(int(inv.max()) + 1 if S else 0, np.int64)
    rep_of_cls[inv[o[first_sorted]]] = o[first_sorted]
    rep = rep_of_cls[inv]
    own = rep == np.arange(S)
    frame = np.zeros(S, np.int64)
    frame[own] = np.floor(sec.centre[own] / lc[own]).astype(np.int64)
    centre_f = sec.centre - frame * lc  # the rep's centre in its frame
    wide = Grid(nx=4 * grid.nx, ny=4 * grid.ny, lx=4 * grid.lx, ly=4 * grid.ly)
    sub = Sections(
        tow=sec.tow[own],
        row=sec.row[own],
        axis=sec.axis[own],
        s=sec.s[own],
        centre=centre_f[own] + lc[own],
        nperp=sec.nperp[own],
        values=sec.values[:, own],
        deviation=sec.deviation[:, own],
    )
    r = discretize(sub, wide, topology.n_tows)
    nc = tor.ncol
    assert nc is not None
    col0 = np.zeros(S, np.int64)
    count = np.zeros(S, np.int64)
    col0[own] = r.sec_col0 - nc[own]
    count[own] = r.sec_count
    if np.any(count[own] > nc[own]):
        raise GeneratorError("a tow section is wider than the specimen: it would overlap itself on the torus")
    rs = segment_ids(r.sec_count)
    ax0 = r.sec_axis[rs] == 0
    ncr = nc[own][rs]
    col = np.where(ax0, r.j, r.i).astype(np.int64) - ncr  # unwrapped, in the section's frame
    wrapped = (col % ncr).astype(np.int32)
    i = np.where(ax0, r.i, wrapped).astype(np.int32)
    j = np.where(ax0, wrapped, r.j).astype(np.int32)
    tow = r.tow.copy()
    # the specimen tow of each record: the class member with the point inside the box in its frame
    ncls = int(inv.max()) + 1 if S else 0
    nmem = np.bincount(inv, minlength=ncls)
    if np.any(nmem > 1):
        multi = np.flatnonzero(nmem[inv] > 1)
        order = multi[np.argsort(inv[multi], kind="stable")]
        ccls = inv[order]
        start = np.searchsorted(ccls, np.arange(ncls))
        slot = np.arange(len(order)) - start[ccls]
        M = int(nmem.max())
        mt = np.full((ncls, M), -1, np.int64)  # member tow per class and slot
        mn = np.zeros((ncls, M), np.int64)  # member's frame offset in cross lengths
        mt[ccls, slot] = sec.tow[order]
        mn[ccls, slot] = np.round((sec.centre[order] - centre_f[rep[order]]) / lc[order]).astype(np.int64)
        rec_cls = inv[np.flatnonzero(own)][rs]
        sel = nmem[rec_cls] > 1
        c = col[sel][:, None] + mn[rec_cls[sel]] * ncr[sel][:, None]  # column in each member's frame
        dist = np.maximum(np.maximum(-c, c - (ncr[sel][:, None] - 1)), 0).astype(float)
        dist[mt[rec_cls[sel]] < 0] = np.inf
        tow[sel] = mt[rec_cls[sel], np.argmin(dist, axis=1)].astype(tow.dtype)
    target = np.zeros(S)
    target[own] = r.sec_area
    rec = Records(
        tow=tow,
        i=i,
        j=j,
        zlo=r.zlo,
        zhi=r.zhi,
        sec_tow=sec.tow.astype(np.int32),
        sec_row=sec.row.astype(np.int32),
        sec_axis=sec.axis.astype(np.int8),
        sec_col0=col0,
        sec_count=count,
        sec_nperp=sec.nperp.astype(float),
        sec_area=target,
        sec_dc=np.where(sec.axis == 0, grid.dy, grid.dx),
    )
    return rec, Torus(**{**tor.__dict__, "frame": frame})


def side_pairs(torus: Torus, rec: Records, genus: np.ndarray):
    """Same-genus section pairs of edge retreat on the torus (those of a periodic specimen).

    Sections keep unwrapped columns in their own frames (:func:`discretize_torus`), so two
    sections on one row share points on the torus where their column ranges meet as they are
    (shift 0) or with one of them moved by the number of columns (one cross length: across a
    side face).  The left one is the one of lower rho in the common frame, each section's rho
    being its tow's, less ``rho_wrap`` per cross length its frame was moved back, and the other's
    moved on by ``rho_wrap`` when it is shifted (the rule of O^(rho) for a genus, the sign of the
    rho difference, applied to the sections where they are).

    Returns
    -------
    left, right, shift : ndarray of int64
        Sections, and the column shift that puts ``right`` in ``left``'s frame.
    """
    assert torus.ncol is not None and torus.rho is not None and torus.rho_wrap is not None
    cnt = rec.sec_count
    ne = np.flatnonzero(cnt > 0)
    nc = torus.ncol[ne]
    c0 = rec.sec_col0[ne]
    c1 = c0 + cnt[ne] - 1
    g = genus[rec.sec_tow[ne]]
    row = rec.sec_row[ne]
    # every section once as it is and once moved on by nc; pairs (as is, moved) share points across
    sid = np.concatenate([ne, ne])
    moved = np.concatenate([np.zeros(len(ne), bool), np.ones(len(ne), bool)])
    a0 = np.concatenate([c0, c0 + nc])
    a1 = np.concatenate([c1, c1 + nc])
    ga = np.concatenate([g, g])
    ra = np.concatenate([row, row])
    ax = np.concatenate([rec.sec_axis[ne], rec.sec_axis[ne]])
    order = np.lexsort((a0, ra, ax, ga))
    gs, rs_, axs, c0s, c1s, ms = ga[order], ra[order], ax[order], a0[order], a1[order], moved[order]
    A, B = [], []
    for k in range(1, len(order)):
        hit = (gs[:-k] == gs[k:]) & (rs_[:-k] == rs_[k:]) & (axs[:-k] == axs[k:]) & (c0s[k:] <= c1s[:-k])
        if not hit.any():
            break
        idx = np.flatnonzero(hit & ~(ms[:-k] & ms[k:]))
        A.append(order[idx])
        B.append(order[idx + k])
    if not A:
        e = np.zeros(0, np.int64)
        return e, e, e
    a, b = np.concatenate(A), np.concatenate(B)
    # (a, b), at most one of them moved: p as it is, q moved on by nc if it is (else shift 0)
    mq = moved[a] | moved[b]
    p = np.where(moved[a], sid[b], sid[a])
    q = np.where(moved[a], sid[a], sid[b])
    keep = p != q
    p, q, mq = p[keep], q[keep], mq[keep]
    fr = np.zeros(len(rec.sec_count)) if torus.frame is None else torus.frame
    rho_s = torus.rho[rec.sec_tow] - fr * torus.rho_wrap  # each section's rho in its frame
    rp = rho_s[p]
    rq = rho_s[q] + np.where(mq, torus.rho_wrap[q], 0.0)
    p_left = rp < rq
    sq = np.where(mq, torus.ncol[q], 0)
    left = np.where(p_left, p, q)
    right = np.where(p_left, q, p)
    shift = np.where(p_left, sq, -sq)
    return left.astype(np.int64), right.astype(np.int64), shift.astype(np.int64)


def wrap_pairs(torus: Torus, left: np.ndarray, right: np.ndarray):
    """Pairs (a, b) of edge-retreat pairs where b is pair a one torus row further on.

    ``left``/``right`` are the section indices of the pairs (:func:`~.edge_retreat.same_genus_pairs`).
    Pair a = (L, R) and pair b = (L', R') are successive when L' is the section after L on its
    loop and R' the one after R: the same two tows on the next row, across the marching faces
    too (a bias tow's continuation past a face is another specimen tow), and whichever pieces
    of a section cut by a side face the two pairs are.

    Returns
    -------
    a, b : ndarray of int64
        Indices into ``left``/``right``.
    """
    n = torus.n_classes
    cls = torus.cls
    nxt = torus.shifted(1)
    key = cls[left] * n + cls[right]
    want = nxt[left] * n + nxt[right]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    lo = np.searchsorted(ks, want, side="left")
    cnt = np.searchsorted(ks, want, side="right") - lo
    a = np.repeat(np.arange(len(left), dtype=np.int64), cnt)
    first = np.zeros(len(cnt), np.int64)  # where each pair's matches start in a
    np.cumsum(cnt[:-1], out=first[1:])
    b = order[np.repeat(lo, cnt) + (np.arange(len(a), dtype=np.int64) - np.repeat(first, cnt))]
    return a, b.astype(np.int64)


class TorusWrap:
    """What edge retreat asks of the torus (:func:`~.edge_retreat.edge_retreat`'s ``wrap``).

    Called as ``wrap(left, right)``: :func:`wrap_pairs`; ``side_pairs(rec)``: :func:`side_pairs`;
    ``ncol``: columns of each section's grid line.
    """

    def __init__(self, torus: Torus, genus: np.ndarray):
        assert torus.ncol is not None
        self.torus = torus
        self.genus = np.asarray(genus, np.int64)
        self.ncol = torus.ncol

    def __call__(self, left: np.ndarray, right: np.ndarray):
        return wrap_pairs(self.torus, left, right)

    def side_pairs(self, rec: Records):
        return side_pairs(self.torus, rec, self.genus)


def abutment_tows(rec: Records, torus: Torus, abut: np.ndarray) -> np.ndarray:
    """Abutment tags (tow_a, tow_b, i, j) of edge retreat with the tows that hold the point.

    Edge retreat tags a pair by its sections' tows; on the torus a section's records at a point
    belong to whichever specimen tow has that point (:func:`discretize_torus`), so each tag's tows
    are those of the records of the two sections at (i, j) (unchanged where none is found).
    ``rec`` must be the records edge retreat returned.

    Notes
    -----
    O(K + S) for K tags.
    """
    if len(abut) == 0:
        return abut
    out = abut.copy()
    S = len(rec.sec_count)
    first = np.searchsorted(rec.sec_tow, np.arange(int(rec.sec_tow.max()) + 2))  # sections by (tow, row)
    start = rec.sec_start
    for c in (0, 1):
        t = abut[:, c].astype(np.int64)
        ax = rec.sec_axis[first[t]]
        row = np.where(ax == 0, abut[:, 2], abut[:, 3]).astype(np.int64)
        col = np.where(ax == 0, abut[:, 3], abut[:, 2]).astype(np.int64)
        s = np.minimum(first[t] + row, S - 1)
        assert torus.ncol is not None
        off = (col - rec.sec_col0[s]) % torus.ncol[s]
        ok = (rec.sec_tow[s] == t) & (off < rec.sec_count[s])
        idx = np.where(ok, start[s] + off, 0)
        out[:, c] = np.where(ok, rec.tow[idx], abut[:, c])
    return out
