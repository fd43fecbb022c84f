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

__all__ = ["zorder_sections"]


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
    """
    lo0, hi0 = rec.zlo, rec.zhi
    lo1, hi1, info = zorder(lo0, hi0, rec.tow, None, Oz, genus, groups=groups, copy=True)
    moved = (lo1 != lo0) | (hi1 != hi0)
    if not moved.any():
        rec.zlo, rec.zhi = lo1, hi1
        info["zorder_sections_shifted"] = 0
        return info
    S = len(rec.sec_count)
    rs = rec.rec_sec
    ln = hi0 - lo0
    d = 0.5 * ((lo1 + hi1) - (lo0 + hi0))  # displacement of each record's mid-point
    del lo1, hi1
    wsum = np.bincount(rs, ln, minlength=S)
    cnt = np.maximum(rec.sec_count, 1)
    # length-weighted mean displacement per section (plain mean for a section of zero-length records)
    shift = np.where(
        wsum > 0,
        np.bincount(rs, ln * d, minlength=S) / np.where(wsum > 0, wsum, 1.0),
        np.bincount(rs, d, minlength=S) / cnt,
    )
    thick = wsum / cnt  # mean interval length of the section (mm): the anchor priority
    sr = shift[rs]
    lo2, hi2 = lo0 + sr, hi0 + sr
    del sr
    lo2, hi2, info2 = zorder(lo2, hi2, rec.tow, None, Oz, genus, groups=groups, copy=False, anchor=thick[rs])
    info["zorder_records_moved"] = int(np.count_nonzero((lo2 != lo0) | (hi2 != hi0)))
    rec.zlo, rec.zhi = lo2, hi2
    info["zorder_unresolved"] = info2["zorder_unresolved"]
    info["zorder_rounds"] = max(info["zorder_rounds"], info2["zorder_rounds"])
    info["zorder_sections_shifted"] = int(np.count_nonzero(shift))
    return info
