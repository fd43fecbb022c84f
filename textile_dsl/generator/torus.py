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

from textile_dsl.generator.discretize import Records
from textile_dsl.generator.trial import Loops

__all__ = ["Torus", "torus_of", "wrap_pairs", "rescale_cut_sections"]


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


def torus_of(sec_tow: np.ndarray, sec_row: np.ndarray, genus: np.ndarray, loops: Loops) -> Torus:
    """The :class:`Torus` of sections (tow, row), from the loops of the trial step.

    ``base`` has one more entry than there are torus tows: ``base[-1]`` is the number of classes.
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
    return Torus(tow=tt, pos=pos.astype(np.int64), length=length_t[tt], base=base, n_tows=len(ukey))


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


def rescale_cut_sections(rec: Records, torus: Torus, area: np.ndarray) -> int:
    """Area rule (2) for the torus sections cut into several specimen sections (in place).

    :func:`~.discretize.discretize` rescales an uncut section's interval lengths so that its
    discrete area is its area A, and leaves a section cut by the specimen edge at the area of its
    part inside.  On the torus the pieces of one cut section (same class: the tow leaving a face
    and its translate entering the opposite one) are one section: here their lengths are
    rescaled together, by ``A / (sum of the pieces' discrete areas)``, about each interval's
    mid-point, and each piece's target area becomes its share.  Returns the number of sections
    rescaled.

    Parameters
    ----------
    rec : Records
        Discretised records (step 2), changed in place.
    torus : Torus
        Torus identity of ``rec``'s sections.
    area : ndarray (S,)
        The trial area A of every section (mm^2).
    """
    S = len(rec.sec_count)
    cls = torus.cls
    has = rec.sec_count > 0
    n_of = np.bincount(cls[has], minlength=torus.n_classes)
    cut = has & (n_of[cls] > 1)
    if not cut.any():
        return 0
    disc = rec.section_area()
    tot = np.bincount(cls[cut], disc[cut], minlength=torus.n_classes)
    scale = np.ones(S)
    good = cut & (tot[cls] > 0)
    scale[good] = area[good] / tot[cls[good]]
    per_rec = np.repeat(scale, rec.sec_count)
    mid = 0.5 * (rec.zlo + rec.zhi)
    half = 0.5 * (rec.zhi - rec.zlo) * per_rec
    sel = per_rec != 1.0
    rec.zlo = np.where(sel, mid - half, rec.zlo)
    rec.zhi = np.where(sel, mid + half, rec.zhi)
    rec.sec_area = np.where(good, disc * scale, rec.sec_area)
    return int(good.sum())
