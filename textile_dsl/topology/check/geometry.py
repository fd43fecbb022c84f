"""Rule 3: the nominal geometry agrees with the topology (O^(z) against z profiles and section heights).

Three rules, each reported under its own name:

- ``"geometry"``: at each crossover (the wavy crossing point found by rule ``"one-crossover"``
  when it ran, else the nominal one shifted by any constant xi) the nominal z profiles and
  section heights ``sqrt(4 A / (pi ar))`` (:func:`textile_dsl.geometry.ellipse_height`) must put
  the tows in the order O^(z) declares.  Wrong centroid order, or surfaces interpenetrating by more
  than :data:`CLASH_FRACTION` of the thinner tow's height, is an error; smaller interpenetration
  (more than :data:`TOUCH_TOL`) is a warning.
- ``"stacked-geometry"``: the same test along the overlap of parallel stacked tows of different
  genera (sampled every 0.02 mm; the worst point is reported).
- ``"sections"`` (opt-in): the nominal elliptical sections are compared at every grid point two
  tows of different genera both cover (warnings, one per pair).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from textile_dsl._util import distinct_rows
from textile_dsl.geometry import ellipse_height, ellipse_width
from textile_dsl.topology.check.nominal import NominalTows, footprints, grid_spacing
from textile_dsl.topology.check.report import CheckReport, Finding, format_point

__all__ = [
    "check_crossover_geometry",
    "check_stacked_geometry",
    "check_sections",
    "check_inclination",
    "TOUCH_TOL",
    "CLASH_FRACTION",
    "MAX_INCLINATION_DEG",
    "FLANK_BLOCK",
]

#: interpenetration (mm) below which nominal tows are considered to merely touch (no report): half
#: the 0.0001 mm the messages print, so that no finding reads "interpenetrate by 0.0000 mm"
TOUCH_TOL = 5e-5
#: inclination (degrees) of a nominal z path above which grid-plane sections lose their meaning:
#: a vertical slice of a tow inclined by phi is 1 / cos(phi) times its normal height (warning)
MAX_INCLINATION_DEG = 60.0
#: interpenetration above this fraction of the thinner tow's height is an error, below it a warning
CLASH_FRACTION = 0.5
#: samples per block of the stacked-geometry rule's flank search (ours: 33 x 8192 float64 = 2 MB
#: per table, small enough for the caches, large enough that the Python loop does not matter)
FLANK_BLOCK = 8192


def _judge(
    report: CheckReport,
    rule: str,
    names: tuple[str, str],
    p: Sequence[float] | np.ndarray,
    zm: float,
    zn: float,
    tm: float,
    tn: float,
    r: int,
    where: str,
) -> None:
    sep = r * (zm - zn)
    need = 0.5 * (tm + tn)
    upper, lower = (names[0], names[1]) if r > 0 else (names[1], names[0])
    zu, zl = (zm, zn) if r > 0 else (zn, zm)
    data = {"z": (float(zm), float(zn)), "height": (float(tm), float(tn)), "gap": float(sep - need)}
    if sep <= 0:
        put = "at the same level" if zu == zl else "below"
        report.add(
            Finding(
                rule,
                "error",
                f"{upper} must be over {lower} {where} {format_point(p)} mm (O^(z)), but the nominal z profiles "
                f"put it {put}: z({upper}) = {zu:.4f}, z({lower}) = {zl:.4f} mm; clash "
                f"{need - sep:.4f} mm",
                names,
                [tuple(map(float, p))],
                data,
            )
        )
        return
    overlap = need - sep
    if overlap > TOUCH_TOL:
        sev = "error" if overlap > CLASH_FRACTION * min(tm, tn) else "warning"
        report.add(
            Finding(
                rule,
                sev,
                f"{upper} over {lower} {where} {format_point(p)} mm: the nominal sections interpenetrate by "
                f"{overlap:.4f} mm (centroids {sep:.4f} mm apart, half heights sum {need:.4f} mm)",
                names,
                [tuple(map(float, p))],
                data,
            )
        )


def check_crossover_geometry(
    T: NominalTows, report: CheckReport, actual: dict[tuple[int, int], np.ndarray]
) -> None:
    """Rule ``"geometry"`` at every listed crossing and every wavy crossing in ``actual``.

    Notes
    -----
    O(K) for K crossings.
    """
    t = T.t
    cr = np.asarray(t.crossings, dtype=np.int64).reshape(-1, 2)
    xy = np.asarray(t.crossing_xy, dtype=float).reshape(-1, 2).copy()
    # which listed crossings the wavy sampling found, by the code lo * N + hi of each (lo, hi) pair
    # (one sort and a search for all: a loop over the panel's 6144 crossings cost ~25 ms)
    n_codes = max(t.n_tows, 1)
    found = np.zeros(len(cr), bool)
    extra: list[tuple[int, int]] = []
    if actual:
        keys = np.asarray(list(actual), dtype=np.int64).reshape(-1, 2)
        codes = keys[:, 0] * n_codes + keys[:, 1]
        by_code = np.argsort(codes, kind="stable")
        listed = np.minimum(cr[:, 0], cr[:, 1]) * n_codes + np.maximum(cr[:, 0], cr[:, 1])
        at = np.minimum(np.searchsorted(codes[by_code], listed), len(codes) - 1)
        found = codes[by_code[at]] == listed
        if found.any():
            xy[found] = np.asarray(list(actual.values()), dtype=float).reshape(-1, 2)[by_code[at[found]]]
        in_listed = np.isin(codes, listed)
        extra = [k for k, listed_k in zip(actual, in_listed.tolist()) if not listed_k]
    # pairs not sampled (straight centrelines): the crossing of the lines shifted by a constant xi
    const = np.array([p["xi"].points[0][1] if p["xi"].is_constant else 0.0 for p in T.prof])
    if len(cr) and np.any(const != 0):
        m, n = cr[:, 0], cr[:, 1]
        nm, nn = t.tow_normal[m], t.tow_normal[n]
        rm = t.tow_offset[m] + const[t.genus[m]]
        rn = t.tow_offset[n] + const[t.genus[n]]
        det = nm[:, 0] * nn[:, 1] - nm[:, 1] * nn[:, 0]
        shifted = np.stack(
            [(rm * nn[:, 1] - rn * nm[:, 1]) / det, (nm[:, 0] * rn - nn[:, 0] * rm) / det], axis=1
        )
        xy[~found] = shifted[~found]
    if extra:
        cr = np.concatenate([cr, np.asarray(extra, np.int64)])
        xy = np.concatenate([xy, np.asarray([actual[k] for k in extra])])
    report.checked["crossovers"] = len(cr)
    if len(cr):
        m, n = cr[:, 0], cr[:, 1]
        sm, sn = T.along(m, xy), T.along(n, xy)
        zm, zn = T.var("z", m, sm), T.var("z", n, sn)
        tm = ellipse_height(T.var("area", m, sm), T.var("aspect", m, sm))
        tn = ellipse_height(T.var("area", n, sn), T.var("aspect", n, sn))
        r = np.asarray(t.oz_pairs(m, n)).astype(int)
        sep = r * (zm - zn)
        bad = (r != 0) & (sep < 0.5 * (tm + tn) - TOUCH_TOL)
        for q in np.nonzero(bad)[0]:
            names = (str(t.tow_names[m[q]]), str(t.tow_names[n[q]]))
            _judge(
                report, "geometry", names, xy[q], zm[q], zn[q], tm[q], tn[q], int(r[q]), "at their crossover"
            )


def check_stacked_geometry(T: NominalTows, report: CheckReport) -> None:
    """Rule ``"stacked-geometry"`` along the overlap of each pair in ``topo.meta.overlaps``.

    The samples of all pairs are evaluated together (one call per profile for all of them);
    only the pairs found interpenetrating are visited one by one, to report them.

    Notes
    -----
    O(P x L / 0.02 mm) for P stacked pairs overlapping over a length L.
    """
    t = T.t
    ov = np.asarray(t.meta.overlaps, dtype=np.int64).reshape(-1, 2)
    report.checked["stacked pairs"] = len(ov)
    pairs, samples = [], []
    for m, n in ov:
        r = int(np.asarray(t.oz_pairs(m, n)))
        if r == 0:
            continue
        lo = max(T.s_range[m, 0], T.s_range[n, 0])
        hi = min(T.s_range[m, 1], T.s_range[n, 1])
        if hi <= lo:
            continue
        pairs.append((int(m), int(n), r, float(t.tow_normal[m] @ t.tow_normal[n])))
        samples.append(np.linspace(lo, hi, max(3, int(np.ceil((hi - lo) / 0.02)) + 1)))
    if not pairs:
        return
    cnt = np.array([len(q) for q in samples])
    s = np.concatenate(samples)
    pm, pn, pr = (np.array([q[c] for q in pairs], np.int64) for c in range(3))
    seg = np.repeat(np.arange(len(pairs)), cnt)
    mm, nn, rr = pm[seg], pn[seg], pr[seg]
    sign = np.array([q[3] for q in pairs])[seg]
    xim, am, arm, zm = T.vars(("xi", "area", "aspect", "z"), mm, s)
    xin, an, arn, zn = T.vars(("xi", "area", "aspect", "z"), nn, s)
    dist = np.abs(sign * (t.tow_offset[nn] + xin) - (t.tow_offset[mm] + xim))
    wm, wn = ellipse_width(am, arm), ellipse_width(an, arn)
    over = dist < 0.5 * (wm + wn) * (1.0 - 1e-9)
    tm, tn = ellipse_height(am, arm), ellipse_height(an, arn)
    # the sections are ellipses side by side: where only their flanks overlap in projection
    # they are thinner than at the centre; take the heights at the worst transverse position.
    # Only the overlapping samples need it (the gap is infinite elsewhere), in blocks: the
    # (samples x 33) tables of a 96 mm panel took 0.7 GB and most of the check's time at once.
    fm, fn = np.ones(len(s)), np.ones(len(s))
    where = np.flatnonzero(over)
    # a sample's factors depend on its five numbers only, and the samples of a panel repeat a few
    # hundred distinct rows (324 of 460 896 in the 8 x 16-cell angle interlock): search once per row
    cols = (dist[where], 0.5 * wm[where], 0.5 * wn[where], tm[where], tn[where])
    rep, inverse = distinct_rows(cols)
    rm, rn = np.empty(len(rep)), np.empty(len(rep))
    for a in range(0, len(rep), FLANK_BLOCK):
        k = rep[a : a + FLANK_BLOCK]
        rm[a : a + len(k)], rn[a : a + len(k)] = _flank_factors(*(c[k] for c in cols))
    fm[where], fn[where] = rm[inverse], rn[inverse]
    tm, tn = tm * fm, tn * fn
    gap = np.where(over, rr * (zm - zn) - 0.5 * (tm + tn), np.inf)
    starts = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    worst = np.minimum.reduceat(gap, starts)
    nbad = np.bincount(seg, weights=gap < -TOUCH_TOL, minlength=len(pairs)).astype(np.int64)
    for u in np.flatnonzero(worst < -TOUCH_TOL):  # pairs in the order of the overlaps, as before
        a, b = starts[u], starts[u] + cnt[u]
        q = a + int(np.argmin(gap[a:b]))
        m, n, r, _ = pairs[u]
        p = T.point(np.array([m]), s[q : q + 1])[0]
        names = (str(t.tow_names[m]), str(t.tow_names[n]))
        _judge(
            report,
            "stacked-geometry",
            names,
            p,
            zm[q],
            zn[q],
            tm[q],
            tn[q],
            r,
            f"where they overlap (worst of {int(nbad[u])} samples) at",
        )


def _flank_factors(
    dist: np.ndarray, am: np.ndarray, an: np.ndarray, tm: np.ndarray, tn: np.ndarray, n: int = 33
) -> tuple[np.ndarray, np.ndarray]:
    """Height factors of two ellipses (half widths ``am``, ``an``; centres ``dist`` apart) at the
    transverse position where the sum of their half heights there is largest.

    Notes
    -----
    O(samples x n).
    """
    lo = np.maximum(-am, dist - an)
    hi = np.minimum(am, dist + an)
    x = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, n)[None, :]
    fm = np.sqrt(np.clip(1.0 - (x / am[:, None]) ** 2, 0.0, 1.0))
    fn = np.sqrt(np.clip(1.0 - ((x - dist[:, None]) / an[:, None]) ** 2, 0.0, 1.0))
    q = np.argmax(tm[:, None] * fm + tn[:, None] * fn, axis=1)
    rows = np.arange(len(q))
    return fm[rows, q], fn[rows, q]


def check_inclination(T: NominalTows, report: CheckReport) -> None:
    """Part of rule ``"geometry"``: a warning for each genus whose nominal z path is steeper than
    :data:`MAX_INCLINATION_DEG` somewhere (named by its first tow in the specimen and the place).

    Notes
    -----
    O(tows + profile points).
    """
    t = T.t
    limit = np.tan(np.deg2rad(MAX_INCLINATION_DEG))
    for gi in range(len(T.genera)):
        z = T.prof[gi]["z"]
        if len(z.points) < 2:
            continue
        s = np.array([p[0] for p in z.points] + [z.points[0][0] + z.period])
        v = np.array([p[1] for p in z.points] + [z.points[0][1]])
        slope = np.abs(np.diff(v) / np.diff(s))
        q = int(np.argmax(slope))
        if slope[q] <= limit:
            continue
        tows = np.nonzero(np.asarray(t.genus) == gi)[0]
        if len(tows) == 0:
            continue
        m = int(tows[0])
        s_loc = 0.5 * (s[q] + s[q + 1])
        lo, hi = T.s_range[m]
        s_abs = s_loc + float(t.tow_phase[m])
        s_abs = lo + float(np.mod(s_abs - lo, z.period))
        p = T.point(np.array([m]), np.array([min(s_abs, hi)]))[0]
        name = str(t.tow_names[m])
        ang = float(np.degrees(np.arctan(slope[q])))
        report.add(
            Finding(
                "geometry",
                "warning",
                f"{name} (genus '{T.genera[gi].name}') is inclined by {ang:.1f} deg near {format_point(p)} mm, "
                f"more than {MAX_INCLINATION_DEG:g} deg: its grid-plane sections are {1 / np.cos(np.arctan(slope[q])):.2f} "
                "times its normal height there",
                (name,),
                [tuple(map(float, p))],
                {"inclination": ang},
            )
        )


def check_sections(T: NominalTows, report: CheckReport, spacing: float | None) -> None:
    """Opt-in rule ``"sections"``: nominal elliptical sections of tows of different genera, evaluated
    at every grid point both cover, must not interpenetrate against O^(z) (warnings, one per pair).

    The section's z-interval at transverse distance r from the centreline is
    ``z +- (h/2) sqrt(1 - (2r/w)^2)``.

    Notes
    -----
    O(covered grid points x tows per point^2).
    """
    t = T.t
    h = grid_spacing(T, spacing)
    x, y, tw, ii, jj = footprints(T, h)
    P = np.stack([x[ii], y[jj]], axis=1)
    s = np.einsum("ij,ij->i", P, t.tow_direction[tw])
    r = np.einsum("ij,ij->i", P, t.tow_normal[tw]) - t.tow_offset[tw] - T.var("xi", tw, s)
    A, ar = T.var("area", tw, s), T.var("aspect", tw, s)
    f = np.sqrt(np.clip(1.0 - (2.0 * r / ellipse_width(A, ar)) ** 2, 0.0, 1.0))
    zc, half = T.var("z", tw, s), 0.5 * ellipse_height(A, ar) * f
    zlo, zhi = zc - half, zc + half
    key = ii * len(y) + jj
    order = np.argsort(key, kind="stable")
    key, tw, zlo, zhi, P = key[order], tw[order], zlo[order], zhi[order], P[order]
    _, start, cnt = np.unique(key, return_index=True, return_counts=True)
    worst: dict[tuple[int, int], tuple[float, int, np.ndarray]] = {}
    n_pairs = 0
    for c in np.unique(cnt[cnt >= 2]):
        base = start[cnt == c]
        ia, ib = np.triu_indices(int(c), 1)
        a = (base[:, None] + ia[None, :]).ravel()
        b = (base[:, None] + ib[None, :]).ravel()
        rel = np.asarray(t.oz_pairs(tw[a], tw[b])).astype(int)
        sel = rel != 0
        a, b, rel = a[sel], b[sel], rel[sel]
        n_pairs += len(a)
        up, lo = np.where(rel > 0, a, b), np.where(rel > 0, b, a)
        ov = zhi[lo] - zlo[up]
        bad = ov > TOUCH_TOL
        for u, l, o, q in zip(tw[up[bad]], tw[lo[bad]], ov[bad], up[bad]):
            k = (int(u), int(l))
            w = worst.get(k)
            if w is None:
                worst[k] = (float(o), 1, P[q])
            else:
                worst[k] = (max(w[0], float(o)), w[1] + 1, P[q] if o > w[0] else w[2])
    report.checked["section pairs"] = n_pairs
    for (u, l), (o, nbad, p) in sorted(worst.items()):
        names = (str(t.tow_names[u]), str(t.tow_names[l]))
        report.add(
            Finding(
                "sections",
                "warning",
                f"{names[0]} over {names[1]}: their nominal elliptical sections interpenetrate at "
                f"{nbad} grid points of {h:.3g} mm, by up to {o:.4f} mm near {format_point(p)} mm",
                names,
                [tuple(map(float, p))],
                {"max": o, "points": nbad, "grid": h},
            )
        )
