"""Step 4 with rigid sections: z-ordering that translates each section instead of shearing it.

The point-wise z-ordering (Sections 3.3(c), 3.4(b), :func:`~.zorder.zorder`) re-stacks every
multiply occupied grid point on its own, keeping the point's centre of mass.  Where tows are
stacked with no clearance (a dense preform) the thin tow of a contact takes most of the move
(the block's centre of mass follows the thick one), point by point, so its section is bent onto
the neighbour's surface: its principal-axis angle becomes the slope of that surface across it,
which changes from one crossing tow to the next.  On the dense angle interlock this replaced the
warp's angle (trial correlation length 3.7 mm) by one correlated over 0.85 mm, and no input
could restore it (docs/validation.md, "Where the corrections decorrelate the section angle").

The paper leaves the rule open ("many plausible rules could be applied for adjusting tow
geometry during z-ordering", Section 3.4; changes of orientation are "left uncontrolled, but
usually modest"); this one controls the orientation and keeps the paper's (i) contiguity and
(ii) interval lengths:

1. the point-wise z-ordering with the centre-of-mass rule (Section 3.4(b)) gives every record
   a displacement;
2. every section (tow x grid line) is translated rigidly, from its state before z-ordering, by
   the mean of its records' displacements weighted by their lengths (what the paper's rule
   moves it by on average; 0 for a section the z-ordering does not touch);
3. the z-ordering runs again on the translated sections, with each re-stacked block anchored on
   its thinnest member (the section of least mean thickness, whose angle a bend changes most):
   that member keeps its translated interval and the others are stacked contiguously on it
   (``zorder(..., anchor=...)``).  The thinnest sections therefore stay rigid and keep their
   trial shape and angle; the thicker ones conform to them.

Where no record needs to move, nothing changes.  Areas are kept exactly (interval lengths are
never changed), and the result is checked like any z-ordering (no overlap, O^(z) obeyed).

Notes
-----
Two z-ordering passes: about twice the cost of step 4.
"""

from __future__ import annotations

import numpy as np

from textile_dsl.generator.discretize import Records
from textile_dsl.generator.zorder import zorder

__all__ = ["BLOCK_RECORDS", "zorder_sections"]


#: Records per block of the section sums (ours: bounds the temporaries; blocks end at section
#: boundaries, so every section's sums are those of one pass; the results do not depend on it).
BLOCK_RECORDS = 1 << 18


def _section_blocks(sec_count: np.ndarray):
    """(s0, s1, r0, r1): runs of whole sections s0..s1-1 owning records r0..r1-1, about
    :data:`BLOCK_RECORDS` records each (a longer section is a run of its own)."""
    end = np.cumsum(sec_count)
    R = int(end[-1]) if len(end) else 0
    s0 = r0 = 0
    S = len(sec_count)
    while s0 < S:
        s1 = int(np.searchsorted(end, r0 + BLOCK_RECORDS, side="right"))
        s1 = min(max(s1, s0 + 1), S)
        r1 = int(end[s1 - 1])
        yield s0, s1, r0, r1
        s0, r0 = s1, r1
    assert r0 == R


def zorder_sections(rec: Records, Oz, genus: np.ndarray, groups) -> dict:
    """Z-order ``rec`` in place, translating sections rigidly and anchoring blocks on the thinnest.

    Parameters
    ----------
    rec : Records
        Records after edge retreat and cycle breaking; ``zlo``/``zhi`` are replaced.
    Oz : ndarray or OrderingRules
        O^(z) (``Oz[m, n]`` lookups).
    genus : ndarray (N_t,)
    groups : (order, starts, sizes)
        Records grouped by grid point (:func:`~.zorder.group_points`).

    Returns
    -------
    dict
        The counters of the first (centre-of-mass) pass (``zorder_points``: points with
        errors in the trial stacking, ...) and ``zorder_sections_shifted``, the sections
        translated; ``zorder_unresolved`` is the second pass's.

    Notes
    -----
    Memory: the intervals before the z-ordering, one working copy (the first pass corrects it,
    then it is overwritten with the translated intervals and the second pass corrects it in
    place), the section index of every record (int32), and per-section sums computed over
    blocks of whole sections.
    """
    lo0, hi0 = rec.zlo, rec.zhi
    lo1, hi1, info = zorder(lo0, hi0, rec.tow, None, Oz, genus, groups=groups, copy=True)
    S = len(rec.sec_count)
    rs: np.ndarray = np.repeat(np.arange(S, dtype=np.int32 if S < 2**31 else np.int64), rec.sec_count)
    wsum = np.zeros(S)
    num = np.zeros(S)
    dsum = np.zeros(S)
    moved = False
    for s0, s1, r0, r1 in _section_blocks(rec.sec_count):
        a0, b0, a1, b1 = lo0[r0:r1], hi0[r0:r1], lo1[r0:r1], hi1[r0:r1]
        if not moved:
            moved = bool(np.any(a1 != a0) or np.any(b1 != b0))
        r = rs[r0:r1] - s0
        ln = b0 - a0
        d = 0.5 * ((a1 + b1) - (a0 + b0))  # displacement of each record's mid-point
        n = s1 - s0
        wsum[s0:s1] = np.bincount(r, ln, minlength=n)
        ln *= d
        num[s0:s1] = np.bincount(r, ln, minlength=n)
        dsum[s0:s1] = np.bincount(r, d, minlength=n)
    if not moved:
        rec.zlo, rec.zhi = lo1, hi1
        info["zorder_sections_shifted"] = 0
        return info
    cnt = np.maximum(rec.sec_count, 1)
    # length-weighted mean displacement per section (plain mean for a section of zero-length records)
    shift = np.where(wsum > 0, num / np.where(wsum > 0, wsum, 1.0), dsum / cnt)
    del num, dsum
    thick = wsum / cnt  # mean interval length of the section (mm): the anchor priority
    # the translated intervals, written over the first pass's (lo0 + shift, as one addition)
    for _s0, _s1, r0, r1 in _section_blocks(rec.sec_count):
        sr = shift[rs[r0:r1]]
        np.add(lo0[r0:r1], sr, out=lo1[r0:r1])
        np.add(hi0[r0:r1], sr, out=hi1[r0:r1])
    lo2, hi2, info2 = zorder(
        lo1, hi1, rec.tow, None, Oz, genus, groups=groups, copy=False, anchor=(thick, rs)
    )
    del rs
    nmoved = 0
    for _s0, _s1, r0, r1 in _section_blocks(rec.sec_count):
        m = lo2[r0:r1] != lo0[r0:r1]
        m |= hi2[r0:r1] != hi0[r0:r1]
        nmoved += int(np.count_nonzero(m))
    info["zorder_records_moved"] = nmoved
    rec.zlo, rec.zhi = lo2, hi2
    info["zorder_unresolved"] = info2["zorder_unresolved"]
    info["zorder_rounds"] = max(info["zorder_rounds"], info2["zorder_rounds"])
    info["zorder_sections_shifted"] = int(np.count_nonzero(shift))
    return info
