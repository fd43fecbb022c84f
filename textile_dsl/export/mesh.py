"""Solid tow meshes from a specimen (Section 3.6 of Rinaldi et al. 2012).

Each tow's discretised sections (Eq. 5) are joined into solid elements with
shared nodes: every occupied grid point ``(i, j)`` of tow ``m`` with a positive
thickness gives two nodes, ``(x_i, y_j, z<)`` and ``(x_i, y_j, z>)``; every grid
cell whose four corners the tow occupies becomes an 8-node hexahedron, and a
cell with exactly three occupied corners (the tow's edge cuts the cell) becomes
a 6-node wedge over the triangle of those corners.  A tow is therefore one body
without internal gaps, and its lateral edge is chamfered where it moves by one
grid step per section.

One triangulation per grid cell: where any tow has a wedge in a cell, every
hexahedron of that cell is split into two wedges along the same diagonal
(:func:`_triangulate`), so all tows over a triangle interpolate linearly over
the same three corners and the order that holds at the corners holds inside
(a hexahedron's bilinear surface and a wedge's plane cross inside the cell
although they are ordered at its corners).  The solids therefore do not
interpenetrate between the grid points (:mod:`textile_dsl.export.overlap`).

Element geometry
----------------
All element edges through the thickness are vertical and the footprints are
grid rectangles or half-rectangles, so the Jacobian determinant of a hexahedron
is ``(dx/2)(dy/2)(t(xi, eta)/2)`` with ``t`` the bilinearly interpolated tow
thickness, and that of a wedge is the same with a linear ``t``: it is positive
everywhere as soon as the thickness is positive at every corner.  Grid points
with ``z> - z< <= min_thickness`` (default 1e-4 mm = 0.1 um; the generator
produces such points where a tow is squeezed to nothing, e.g. 59 of 19019
points of an angle-interlock cell at 120 x 60) are left out of the mesh:
an element with a corner of zero thickness has a zero Jacobian there, and a
nearly-zero one is useless to a finite-element code.  Their volume is
negligible (< min_thickness x dx x dy each) and is counted in
``TowMesh.dropped_points``.

Volume
------
The mesh volume of a tow is the trapezoid rule of its thickness over the
footprint hull of its grid points: ``V_mesh = sum_p w_p t_p dx dy`` with
``w_p = 1`` for every point whose four surrounding cells are hexahedra of the
tow, and ``w_p < 1`` on the footprint boundary (1/2 on a straight edge).  The
specimen's point sum ``sum_p t_p dx dy`` (a midpoint rule that gives every
point a full tile) is larger by ``sum_p (1 - w_p) t_p dx dy``, a boundary term
of order ``dx / tow width`` that vanishes with grid refinement
(:meth:`TowMesh.nodal_weights <textile_dsl.export.towmesh.TowMesh.nodal_weights>` gives ``w_p``).

Node ordering follows meshio (and Abaqus/Gmsh): a hexahedron is the bottom
quadrilateral counter-clockwise seen from +z then the top one; a wedge is the
bottom triangle counter-clockwise seen from +z then the top one.

Contacts
--------
Contacts tagged by the generator (``specimen.contacts``) become node sets and
element-face sets (Abaqus face numbers S1..S6), one pair per contacting pair of
tows and kind: for a z-contact the top faces of the lower tow and the bottom
faces of the upper tow whose corners are all contact points; for an abutment
the lateral boundary faces of each tow whose two edge ends are abutment points.
The generator's abutment marker is a zero-length interval of both tows at the
common point; the mesh gives both tows the same interval there
(:mod:`textile_dsl.export.facets`), so they meet on a shared facet (Fig. 7(b))
and the abutment sets are its faces.  Where no facet can be made (another tow
between the two markers), the markers are not meshed and each tow ends one grid
step short of the point, as its facing facet.

Modules
-------
:mod:`~textile_dsl.export.towmesh` (the :class:`TowMesh` type),
:mod:`~textile_dsl.export.quality` (Jacobians, volumes),
:mod:`~textile_dsl.export.footprint` (element footprints on the grid),
:mod:`~textile_dsl.export.contacts` (contact sets),
:mod:`~textile_dsl.export.facets` (abutment facets),
:mod:`~textile_dsl.export.overlap` (interpenetration inside the elements),
:mod:`~textile_dsl.export.smoothing` (step 7),
:mod:`~textile_dsl.export.interpolate` (the solid inside an element, shared with
:mod:`~textile_dsl.export.voxelize`).

Notes
-----
Building the mesh costs O(P log P) for P occupied grid points (sorting and
``searchsorted`` lookups); there is no loop over elements or tows in Python.
"""

from __future__ import annotations

import numpy as np

from textile_dsl._util import segment_ids, segment_offsets
from textile_dsl.errors import FormatError, OptionError
from textile_dsl.export.contacts import contact_sets
from textile_dsl.export.facets import abutment_facets
from textile_dsl.export.footprint import lookup
from textile_dsl.export.smoothing import smooth_lateral_edges
from textile_dsl.export.towmesh import CONTACT_PREFIX, HEX_LATERAL_FACES, WEDGE_LATERAL_FACES, TowMesh
from textile_dsl.generator.specimen import Occupancy, Specimen

__all__ = [
    "TowMesh",
    "build_mesh",
    "section_tangents",
    "CONTACT_PREFIX",
    "HEX_LATERAL_FACES",
    "WEDGE_LATERAL_FACES",
]

# corner offsets of a cell, counter-clockwise seen from +z
_CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.int64)


def _window_sum(a: np.ndarray, h: int) -> np.ndarray:
    """Sum over a centred window of half-width h along axis 1 (zero padding)."""
    n = a.shape[1]
    c = np.concatenate([np.zeros((a.shape[0], 1)), np.cumsum(a, axis=1)], axis=1)
    lo = np.clip(np.arange(n) - h, 0, n)
    hi = np.clip(np.arange(n) + h + 1, 0, n)
    return c[:, hi] - c[:, lo]


def section_tangents(spec: Specimen, occ: Occupancy, window: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent of each tow's centroid path at each of its sections.

    The path of tow m is ``(a_s, c_t(s), c_z(s))`` with ``a_s`` the grid
    coordinate along its marching axis (``tow_axis``) and ``c_t``, ``c_z`` the
    thickness-weighted centroid of its section s in the transverse grid
    coordinate and in z.  Its slopes are least-squares slopes over the sections
    ``s - window .. s + window`` present (robust to one-point jumps of a section
    edge after edge retreat).  Sections with fewer than two neighbours fall
    back to the nominal ``tow_direction``.

    Returns
    -------
    tangents : ndarray, (N_t, N_s, 3)
        N_s = max(N_x, N_y); NaN where the tow has no section.
    present : ndarray of bool, (N_t, N_s)

    Notes
    -----
    O(N_t x N_s) memory and time (dense per-tow section arrays, cumulative sums).

    A periodic-deviation specimen (``spec.periodic``) is one period of a periodic textile: its
    paths are those of the torus sections (:func:`_torus_tangents`), so a tow's window runs on
    past the faces and the pieces of a section cut by a side face are one section.
    """
    if getattr(spec, "periodic", False):
        return _torus_tangents(spec, occ, window)
    topo = spec.topology
    nt = topo.n_tows
    x, y = np.asarray(spec.x, float), np.asarray(spec.y, float)
    ns = max(len(x), len(y))
    axis = np.asarray(topo.tow_axis, np.int64)[occ.tow]
    s = np.where(axis == 0, occ.i, occ.j).astype(np.int64)
    trans = np.where(axis == 0, y[occ.j], x[occ.i])
    t = occ.zhi - occ.zlo
    zm = 0.5 * (occ.zhi + occ.zlo)
    key = occ.tow.astype(np.int64) * ns + s
    W = np.bincount(key, weights=t, minlength=nt * ns).reshape(nt, ns)
    Ct = np.bincount(key, weights=t * trans, minlength=nt * ns).reshape(nt, ns)
    Cz = np.bincount(key, weights=t * zm, minlength=nt * ns).reshape(nt, ns)
    present = W > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        Ct = np.where(present, Ct / np.where(present, W, 1), 0.0)
        Cz = np.where(present, Cz / np.where(present, W, 1), 0.0)
    tax = np.asarray(topo.tow_axis, np.int64)
    a = np.where(
        tax[:, None] == 0, np.pad(x, (0, ns - len(x)))[None, :], np.pad(y, (0, ns - len(y)))[None, :]
    )
    m = present.astype(float)
    S0 = _window_sum(m, window)
    S1 = _window_sum(m * a, window)
    S2 = _window_sum(m * a * a, window)
    den = S0 * S2 - S1 * S1
    ok = (S0 >= 2) & (den > 1e-300)
    slope = {}
    for name, c in (("t", Ct), ("z", Cz)):
        Sc = _window_sum(m * c, window)
        Sac = _window_sum(m * a * c, window)
        with np.errstate(invalid="ignore", divide="ignore"):
            slope[name] = np.where(ok, (S0 * Sac - S1 * Sc) / np.where(ok, den, 1.0), np.nan)
    return _unit_tangents(topo, tax, ok, slope["t"], slope["z"], present), present


def _unit_tangents(topo, tax, ok, slope_t, slope_z, present) -> np.ndarray:
    """Unit tangents (N_t, rows, 3) from the slopes of the transverse coordinate and of z per unit
    marching coordinate; the nominal direction where ``ok`` is False, NaN where not ``present``."""
    d = np.asarray(topo.tow_direction, float)
    # nominal slope of the transverse coordinate per unit marching coordinate
    with np.errstate(invalid="ignore", divide="ignore"):
        nominal = np.where(tax == 0, d[:, 1] / d[:, 0], d[:, 0] / d[:, 1])
    st = np.where(ok, slope_t, nominal[:, None])
    sz = np.where(ok, slope_z, 0.0)
    T = np.empty(st.shape + (3,))
    ax0 = (tax == 0)[:, None]
    T[..., 0] = np.where(ax0, 1.0, st)
    T[..., 1] = np.where(ax0, st, 1.0)
    T[..., 2] = sz
    T /= np.linalg.norm(T, axis=2, keepdims=True)
    T[~present] = np.nan
    return T


def _torus_tangents(spec: Specimen, occ: Occupancy, window: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`section_tangents` of a periodic-deviation specimen, on the torus.

    Each record belongs to the torus section (genus, loop, position) of its (tow, row)
    (:func:`textile_dsl.generator.trial.periodic_loops`; a section and its translates by the cross
    length are one).  Its transverse coordinate is taken in the frame of the loop's nominal line,
    unwrapped along the loop (``t0 + p * dt`` at position p: the record moved by whole cross
    lengths to within half of one of it), so a section held partly at each side face is one
    section.  The centroids are those of the torus sections, the least-squares window runs over
    positions p - window .. p + window around the loop (one loop further on: the marching
    coordinate and the nominal line advanced by the loop's length and drift), and every
    (tow, row) takes its torus section's tangent.
    """
    from textile_dsl.generator.grid import make_grid
    from textile_dsl.generator.trial import periodic_loops, tow_geometry

    topo = spec.topology
    nt = topo.n_tows
    g = make_grid(topo.size, grid=(len(spec.x), len(spec.y)))
    x, y = np.asarray(spec.x, float), np.asarray(spec.y, float)
    ns = max(g.nx, g.ny)
    loops = periodic_loops(topo, g)
    tax = np.asarray(topo.tow_axis, np.int64)
    gen = np.asarray(topo.genus, np.int64)
    tkey = gen * (int(loops.loop.max(initial=0)) + 1) + loops.loop
    _, tt = np.unique(tkey, return_inverse=True)  # torus tow of every specimen tow
    nT = int(tt.max()) + 1 if nt else 0
    R_T = np.zeros(nT, np.int64)
    R_T[tt] = loops.length
    Rm = int(R_T.max(initial=1))
    pos = np.zeros((nt, ns), np.int64)
    nom = np.zeros((nt, ns))
    for m in range(nt):
        nm = tow_geometry(topo, g, m)[3]
        nom[m, : len(nm)] = nm
        pos[m, : len(nm)] = loops.position[m]
    L_t = np.where(tax == 0, float(topo.size[1]), float(topo.size[0]))
    da_t = np.where(tax == 0, g.dx, g.dy)
    inc_t = np.where(len(x) > 1, nom[:, 1] - nom[:, 0], 0.0)  # nominal shift per row (linear)
    # the loop's nominal line: t0 + p * inc, t0 from a tow at position 0 of the loop (or any p)
    L_T, da_T, inc_T, t0_T = np.zeros(nT), np.zeros(nT), np.zeros(nT), np.zeros(nT)
    for m in range(nt):
        T = tt[m]
        L_T[T], da_T[T], inc_T[T] = L_t[m], da_t[m], inc_t[m]
        t0_T[T] = nom[m, 0] - pos[m, 0] * inc_t[m]
    axis = tax[occ.tow]
    r = np.where(axis == 0, occ.i, occ.j).astype(np.int64)
    trans = np.where(axis == 0, y[occ.j], x[occ.i])
    T_r = tt[occ.tow]
    p_r = pos[occ.tow, r]
    Lr = L_T[T_r]
    line = t0_T[T_r] + p_r * inc_T[T_r]
    tl = line + np.mod(trans - line + 0.5 * Lr, Lr) - 0.5 * Lr
    t = occ.zhi - occ.zlo
    zm = 0.5 * (occ.zhi + occ.zlo)
    key = T_r * Rm + p_r
    W = np.bincount(key, weights=t, minlength=nT * Rm).reshape(nT, Rm)
    Ct = np.bincount(key, weights=t * tl, minlength=nT * Rm).reshape(nT, Rm)
    Cz = np.bincount(key, weights=t * zm, minlength=nT * Rm).reshape(nT, Rm)
    here = W > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        Ct = np.where(here, Ct / np.where(here, W, 1), 0.0)
        Cz = np.where(here, Cz / np.where(here, W, 1), 0.0)
    p = np.arange(Rm)[None, :]
    Rc = np.maximum(R_T, 1)[:, None]
    S0 = np.zeros((nT, Rm))
    S1, S2, St, Sat, Sz, Saz = (np.zeros((nT, Rm)) for _ in range(6))
    rows = np.arange(nT)[:, None]
    for k in range(-window, window + 1):
        q = p + k
        wrap = np.floor_divide(q, Rc)
        qq = q - wrap * Rc
        mk = here[rows, qq].astype(float)
        ak = (p + k) * da_T[:, None]  # the marching coordinate runs on around the loop
        tk = Ct[rows, qq] + wrap * (R_T * inc_T)[:, None]
        zk = Cz[rows, qq]
        S0 += mk
        S1 += mk * ak
        S2 += mk * ak * ak
        St += mk * tk
        Sat += mk * ak * tk
        Sz += mk * zk
        Saz += mk * ak * zk
    den = S0 * S2 - S1 * S1
    ok = (S0 >= 2) & (den > 1e-300)
    with np.errstate(invalid="ignore", divide="ignore"):
        sl_t = np.where(ok, (S0 * Sat - S1 * St) / np.where(ok, den, 1.0), np.nan)
        sl_z = np.where(ok, (S0 * Saz - S1 * Sz) / np.where(ok, den, 1.0), np.nan)
    # back to (tow, row); presence is the tow's own
    tkey_r = occ.tow.astype(np.int64) * ns + r
    present = (np.bincount(tkey_r, weights=t, minlength=nt * ns) > 0).reshape(nt, ns)
    okm = ok[tt[:, None], pos]
    return _unit_tangents(topo, tax, okm, sl_t[tt[:, None], pos], sl_z[tt[:, None], pos], present), present


def _sorted(occ: Occupancy, nx: int, ny: int) -> Occupancy:
    """``occ`` sorted by (tow, i, j) (itself when it already is)."""
    key = (np.asarray(occ.tow, np.int64) * nx + occ.i) * ny + occ.j
    if not np.any(np.diff(key) < 0):
        return occ
    o = np.argsort(key, kind="stable")
    return Occupancy(occ.tow[o], occ.i[o], occ.j[o], occ.zlo[o], occ.zhi[o])


def _triangulate(c_t, c_i, c_j, corner, count, ny, zlo, zhi):
    """Elements of the candidate cells, one triangulation per grid cell for all tows.

    A candidate with four occupied corners is a hexahedron, one with three a wedge over their
    triangle; a triangle uses one of the cell's two diagonals (missing corner 0 or 2: the
    diagonal 1-3; 1 or 3: the diagonal 0-2).  Where any tow has a wedge in a cell, every
    hexahedron of that cell is split into two wedges along the cell's diagonal, so all tows
    over a triangle interpolate linearly over the same three corners and keep between them
    the order that holds at the corners.  In the rare cell where wedges use both diagonals,
    the cell's diagonal is the one more wedges use (ties: 0-2); a wedge on the other diagonal
    overlaps an element on it over a quarter of the cell (two shared corners and the centre,
    where each interpolates its own diagonal), and is kept only if its tow is on one side of
    every such element at those three points (below or above within 1e-9 mm), else it is
    left out (counted).  Likewise, of two elements over one footprint whose tows are not on one
    side of each other at all its corners (same-genus tows changing order between rows,
    O^(z) = 0), the thinner is left out (counted), as they would cross inside it.

    Returns
    -------
    c_t, c_i, c_j : ndarray
        Tow and cell of each element (hexahedra and wedges, candidates' order; a split
        hexahedron gives two consecutive wedges).
    corner : ndarray, (E, 4)
        Corner rows, -1 at a wedge's missing corner.
    missing : ndarray of int8, (E,)
        -1 for a hexahedron, the missing corner of a wedge.
    conflicts : int
        Elements left out for crossing another tow's element over their cell.
    """
    is_hex = count == 4
    is_wedge = count == 3
    miss = np.where(is_wedge, np.argmin(corner >= 0, axis=1), -1)
    cell = c_i.astype(np.int64) * ny + c_j
    # per cell: wedges on diagonal 1-3 (missing 0, 2) and on 0-2 (missing 1, 3)
    wsel = np.flatnonzero(is_wedge)
    ucell, winv = np.unique(cell[wsel], return_inverse=True)
    d02 = (miss[wsel] % 2).astype(bool)
    n02 = np.bincount(winv, weights=d02, minlength=len(ucell))
    n13 = np.bincount(winv, weights=~d02, minlength=len(ucell))
    use02 = n02 >= n13  # the cell's diagonal
    # hexahedra in a cell with wedges: two wedges each along the cell's diagonal
    hsel = np.flatnonzero(is_hex)
    pos = np.searchsorted(ucell, cell[hsel])
    posc = np.minimum(pos, max(len(ucell) - 1, 0))
    split = (pos < len(ucell)) & (ucell[posc] == cell[hsel]) if len(ucell) else np.zeros(len(hsel), bool)
    hs = hsel[split]
    # element list: every candidate with 3 or 4 corners once, a split one twice
    rep = (is_hex | is_wedge).astype(np.int64)
    rep[hs] = 2
    src = np.repeat(np.arange(len(count)), rep)
    first = np.ones(len(src), bool)
    first[1:] = src[1:] != src[:-1]
    m = miss[src].astype(np.int8)
    d_of = np.zeros(len(count), np.int8)  # 0: not split, 1: split on 1-3, 2: split on 0-2
    d_of[hs] = np.where(use02[posc[split]], 2, 1)
    ds = d_of[src]
    # diagonal 0-2: triangles missing 1 and 3; diagonal 1-3: missing 0 and 2
    m = np.where(ds == 2, np.where(first, 1, 3), np.where(ds == 1, np.where(first, 0, 2), m)).astype(np.int8)
    cr = corner[src].copy()
    w = m >= 0
    cr[np.flatnonzero(w), m[w].astype(np.int64)] = -1
    # wedges off their cell's diagonal: check them against the elements on it
    ecell = cell[src]
    wpos = np.searchsorted(ucell, ecell)
    wposc = np.minimum(wpos, max(len(ucell) - 1, 0))
    in_w = w & (wpos < len(ucell))
    e02 = (m % 2).astype(bool)
    if len(ucell):
        in_w &= ucell[wposc] == ecell
        off = in_w & (e02 != use02[wposc])
    else:
        off = np.zeros(len(src), bool)
    keep = np.ones(len(src), bool)
    conflicts = 0
    if off.any():
        o_el = np.flatnonzero(off)
        on = np.flatnonzero(in_w & ~off)
        on_s = on[np.argsort(ecell[on], kind="stable")]
        ck = ecell[on_s]
        s0 = np.searchsorted(ck, ecell[o_el], side="left")
        n = np.searchsorted(ck, ecell[o_el], side="right") - s0
        f = segment_ids(n)
        pe, qe = o_el[f], on_s[s0[f] + segment_offsets(n)]
        other = c_t[src][pe] != c_t[src][qe]
        pe, qe = pe[other], qe[other]
        # the quarter both cover: the two corners neither misses, and the cell centre
        mp, mq = m[pe].astype(np.int64), m[qe].astype(np.int64)
        ar = np.arange(4)
        shared = (ar[None, :] != mp[:, None]) & (ar[None, :] != mq[:, None])
        sc = np.sort(np.where(shared, ar[None, :], 9), axis=1)[:, :2]
        below = np.ones(len(pe), bool)  # p's tow below q's
        above = np.ones(len(pe), bool)
        for k in range(2):
            rp, rq = cr[pe, sc[:, k]], cr[qe, sc[:, k]]
            below &= zhi[rp] <= zlo[rq] + 1e-9
            above &= zhi[rq] <= zlo[rp] + 1e-9

        def centre(e, z):
            # a triangle's value at the cell centre: the mean of its diagonal's two corners
            d = (m[e] % 2).astype(bool)  # missing 1/3: diagonal 0-2
            c1 = np.where(d, 0, 1)
            c2 = np.where(d, 2, 3)
            return 0.5 * (z[cr[e, c1]] + z[cr[e, c2]])

        below &= centre(pe, zhi) <= centre(qe, zlo) + 1e-9
        above &= centre(qe, zhi) <= centre(pe, zlo) + 1e-9
        bad = np.unique(pe[~(below | above)])
        keep[bad] = False
        conflicts = int(len(bad))
    # two elements over the same footprint (two hexahedra, or wedges over one triangle) whose
    # tows are not on one side of each other at all its corners (same-genus tows that change
    # order between rows, O^(z) = 0) would cross inside it: the thinner is left out
    same = np.flatnonzero(keep)
    fkey = (ecell[same] * 5 + (m[same].astype(np.int64) + 1)).astype(np.int64)
    so = same[np.argsort(fkey, kind="stable")]
    fk = (ecell[so] * 5 + (m[so].astype(np.int64) + 1)).astype(np.int64)
    brk = np.flatnonzero(np.r_[True, fk[1:] != fk[:-1]])
    sizes = np.diff(np.r_[brk, len(fk)])
    tw = c_t[src]
    crossing = 0
    for k in np.unique(sizes[sizes >= 2]):
        k = int(k)
        G = so[brk[sizes == k][:, None] + np.arange(k)]
        for x, y in zip(*np.triu_indices(k, 1)):
            pe, qe = G[:, x], G[:, y]
            okp = keep[pe] & keep[qe] & (tw[pe] != tw[qe])
            rp, rq = cr[pe], cr[qe]
            has = rp >= 0
            zlp, zhp = np.where(has, zlo[np.maximum(rp, 0)], 0.0), np.where(has, zhi[np.maximum(rp, 0)], 0.0)
            zlq, zhq = np.where(has, zlo[np.maximum(rq, 0)], 0.0), np.where(has, zhi[np.maximum(rq, 0)], 0.0)
            below = np.all(~has | (zhp <= zlq + 1e-9), axis=1)
            above = np.all(~has | (zhq <= zlp + 1e-9), axis=1)
            bad = okp & ~below & ~above
            if bad.any():
                tp = np.where(has, zhp - zlp, 0.0).sum(axis=1)
                tq = np.where(has, zhq - zlq, 0.0).sum(axis=1)
                drop_e = np.where(tp <= tq, pe, qe)[bad]
                crossing += int(len(np.unique(drop_e)))
                keep[drop_e] = False
    conflicts += crossing
    return c_t[src][keep], c_i[src][keep], c_j[src][keep], cr[keep], m[keep], conflicts


def build_mesh(
    spec: Specimen,
    *,
    min_thickness: float = 1e-4,
    smooth_edges: bool = False,
    smooth_passes: int = 2,
    fibre_window: int = 2,
    occupancy: Occupancy | None = None,
) -> TowMesh:
    """Mesh the tows of ``spec`` into hexahedra and wedges with shared nodes.

    Parameters
    ----------
    spec : Specimen
    min_thickness : float
        Grid points with ``z> - z< <= min_thickness`` (mm, default 1e-4) are left out
        (see module notes); ``0`` keeps every point of positive thickness.
    smooth_edges : bool
        Apply the lateral edge smoothing of Appendix A ("step 7"), see :func:`textile_dsl.export.smoothing.smooth_lateral_edges`.
    smooth_passes : int
        Smoothing passes.
    fibre_window : int
        Half-width (sections) of the least-squares window for the fibre direction.
    occupancy : Occupancy, optional
        Mesh these tows instead of ``spec.occ`` (e.g. ``spec.trial``).

    Returns
    -------
    TowMesh

    Notes
    -----
    O(P log P) time and O(P) memory for P occupied grid points.
    """
    if min_thickness < 0:
        raise OptionError(f"min_thickness must be >= 0, not {min_thickness}")
    topo = spec.topology
    x = np.asarray(spec.x, float)
    y = np.asarray(spec.y, float)
    nx, ny = len(x), len(y)
    if nx < 2 or ny < 2:
        raise FormatError("a specimen grid needs at least 2 x 2 points to be meshed")
    if np.any(np.diff(x) <= 0) or np.any(np.diff(y) <= 0):
        raise FormatError("specimen grid coordinates x and y must be strictly increasing")
    occ0 = spec.occ if occupancy is None else occupancy
    facets = 0
    if occupancy is None and len(spec.contacts):
        # abutting tows meet on a shared facet instead of ending one grid step short of it
        occ0, facets = abutment_facets(
            _sorted(occ0, nx, ny), spec.contacts, np.asarray(topo.tow_axis), nx, ny, min_thickness
        )
    tow = np.asarray(occ0.tow, np.int64)
    keep = (np.asarray(occ0.zhi, float) - np.asarray(occ0.zlo, float)) > min_thickness
    dropped = int((~keep).sum())
    occ = Occupancy(
        tow[keep].astype(np.int32),
        np.asarray(occ0.i)[keep].astype(np.int32),
        np.asarray(occ0.j)[keep].astype(np.int32),
        np.asarray(occ0.zlo, float)[keep],
        np.asarray(occ0.zhi, float)[keep],
    )
    pkey = (occ.tow.astype(np.int64) * nx + occ.i) * ny + occ.j
    if np.any(np.diff(pkey) < 0):
        order = np.argsort(pkey, kind="stable")
        occ = Occupancy(occ.tow[order], occ.i[order], occ.j[order], occ.zlo[order], occ.zhi[order])
        pkey = pkey[order]
    if np.any(np.diff(pkey) == 0):
        raise FormatError("specimen occupancy lists a (tow, grid point) twice")
    P = len(occ)
    T = occ.tow.astype(np.int64)
    I = occ.i.astype(np.int64)
    J = occ.j.astype(np.int64)

    # candidate cells (>= 3 occupied corners, so corner 00 or corner 11 is occupied): the cells whose
    # lower-left corner is a point, plus those whose upper-right corner is a point and lower-left is not;
    # no duplicates, no sort
    ok_a = (I < nx - 1) & (J < ny - 1)
    ok_b = (I >= 1) & (J >= 1)
    b00 = np.where(ok_b, lookup(pkey, (T * nx + I - 1) * ny + J - 1), 0)
    ok_b &= b00 < 0
    c_t = np.concatenate([T[ok_a], T[ok_b]])
    c_i = np.concatenate([I[ok_a], I[ok_b] - 1])
    c_j = np.concatenate([J[ok_a], J[ok_b] - 1])
    corner = np.stack([lookup(pkey, (c_t * nx + c_i + di) * ny + c_j + dj) for di, dj in _CORNERS], axis=1)
    count = (corner >= 0).sum(axis=1)
    corner = corner.astype(np.int32) if P < 2**31 - 1 else corner
    c_t, c_i, c_j, corner, missing, n_conflict = _triangulate(
        c_t, c_i, c_j, corner, count, ny, occ.zlo, occ.zhi
    )
    is_hex = missing < 0
    is_wedge = ~is_hex
    hex_rows = corner[is_hex]
    wc = corner[is_wedge]
    missing = missing[is_wedge]
    tri = np.take_along_axis(wc, (missing[:, None] + np.array([1, 2, 3])[None, :]) % 4, axis=1)
    del corner

    # nodes: a bottom and a top node for every point used by an element (isolated points get none)
    used = np.zeros(P, bool)
    used[hex_rows.ravel()] = True
    used[tri.ravel()] = True
    rank = np.cumsum(used, dtype=np.int64) - 1
    isolated = int(P - np.count_nonzero(used))
    ku = np.flatnonzero(used)
    points = np.empty((2 * len(ku), 3))
    points[0::2, 0] = x[I[ku]]
    points[1::2, 0] = points[0::2, 0]
    points[0::2, 1] = y[J[ku]]
    points[1::2, 1] = points[0::2, 1]
    points[0::2, 2] = occ.zlo[ku]
    points[1::2, 2] = occ.zhi[ku]
    node_tow = np.repeat(occ.tow[ku], 2).astype(np.int32)
    del ku

    def _conn(rows, rank):
        out = np.empty((len(rows), 2 * rows.shape[1]), np.int64)
        b = rank[rows]
        np.multiply(b, 2, out=out[:, : rows.shape[1]])
        np.add(out[:, : rows.shape[1]], 1, out=out[:, rows.shape[1] :])
        return out

    hexa = _conn(hex_rows, rank)
    wed = _conn(tri, rank)
    del tri
    point_node = np.where(used[:, None], 2 * rank[:, None] + np.array([0, 1]), -1)  # (P, 2) bottom/top node
    del rank, used

    elem_tow = np.concatenate([c_t[is_hex], c_t[is_wedge]]).astype(np.int32)
    elem_cell = np.empty((len(elem_tow), 2), np.int32)
    nh = int(is_hex.sum())
    elem_cell[:nh, 0], elem_cell[:nh, 1] = c_i[is_hex], c_j[is_hex]
    elem_cell[nh:, 0], elem_cell[nh:, 1] = c_i[is_wedge], c_j[is_wedge]
    elem_missing = np.concatenate([np.full(nh, -1), missing]).astype(np.int8)
    corner_rows = np.concatenate([hex_rows, wc])
    del hex_rows, wc, c_t, c_i, c_j

    # fibre direction: mean of the tangents of the element's two sections
    tang, present = section_tangents(spec, occ, window=fibre_window)
    np.nan_to_num(tang, copy=False)
    tax = np.asarray(topo.tow_axis, np.int64)[elem_tow]
    s0 = np.where(tax == 0, elem_cell[:, 0], elem_cell[:, 1]).astype(np.int64)
    del tax
    f = tang[elem_tow, s0]
    f += tang[elem_tow, s0 + 1]
    del s0
    nrm = np.linalg.norm(f, axis=1)
    bad = nrm <= 0
    f /= np.where(bad, 1.0, nrm)[:, None]
    if bad.any():
        f[bad, :2] = np.asarray(topo.tow_direction, float)[elem_tow[bad]]
        f[bad, 2] = 0.0
    del nrm, bad

    mesh = TowMesh(
        points=points,
        node_tow=node_tow,
        hexahedra=hexa,
        wedges=wed,
        elem_tow=elem_tow,
        elem_cell=elem_cell,
        elem_missing=elem_missing,
        elem_fibre=f,
        tow_names=np.asarray(topo.tow_names, dtype=str),
        genus_names=np.asarray(topo.genus_names, dtype=str),
        tow_genus=np.asarray(topo.genus, np.int32),
        grid_x=x,
        grid_y=y,
        dropped_points=dropped,
        isolated_points=isolated,
        dropped_wedges=n_conflict,
        facets=facets,
        corner_rows=corner_rows,
        kept=occ,
    )
    contact_sets(mesh, spec, occ, pkey, point_node, nx, ny)
    if smooth_edges:
        smooth_lateral_edges(mesh, passes=smooth_passes)
    return mesh
