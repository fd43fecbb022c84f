"""Audit of contacts and solids (issue 12, section 2): many seeds of every bundled architecture.

For every bundled architecture (plus the dense angle interlock of ``tests/data``, tows touching
at zero nominal clearance), seeds ``0 .. N-1``, the generator procedure taking the seeds in turn
(seed s uses ``PROCEDURES[s % 3]``), one unit cell on the default grid; per specimen:

* at the grid points, every record, zero-length ones included: pairs of records overlapping
  (each starting more than 1e-9 mm below the other's top) and pairs not ordered as O^(z) says
  (:func:`textile_dsl.generator.verify.check_occupancy`);
* the z-contacts: touching pairs of positive-length records (consecutive in z at a point,
  within 1e-9 mm) that are not tagged, and tagged ones that do not touch;
* inside the elements of the exported solid mesh (``build_mesh``, default options): points of a
  7 x 7 lattice of every grid cell where two tows' elements overlap by more than 1e-9 mm
  (:func:`textile_dsl.export.overlap.solid_overlaps`), and the deepest such overlap;
* counts of the corrections that make this hold: zero-length records, abutments, the abutments
  whose two tows O^(z) puts on opposite sides of a third tow lying between them at the point
  (they do not meet there: no shared facet can exist), the abutments meshed as a shared facet,
  wedges left out of a cell with two diagonals.

Usage::

    .venv/bin/python benchmarks/audit_contacts.py [--seeds 1000] [--workers 2] [--only NAME ...]

Prints one line per architecture and the totals; exits 1 if any interpenetration, order
violation or untagged contact was found.  Reproducible: the figures do not depend on the
number of workers.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

DENSE = Path(__file__).resolve().parent.parent / "tests" / "data" / "angle_interlock_dense.tex"
FIELDS = (
    "specimens",
    "records",
    "zero_length",
    "pairs",
    "overlaps",
    "order_errors",
    "zero_length_errors",
    "contacts",
    "untagged",
    "tagged_apart",
    "abutments",
    "separated",
    "facets",
    "samples",
    "element_overlaps",
    "dropped_wedges",
)


def _untagged(spec, tol=1e-9):
    """(touching pairs of positive length not tagged, tagged z-contacts that do not touch)."""
    occ = spec.occ
    idx = np.flatnonzero((occ.zhi - occ.zlo) > 1e-12)
    ny = len(spec.y)
    key = occ.i[idx].astype(np.int64) * ny + occ.j[idx]
    o = idx[np.lexsort((occ.zlo[idx], key))]
    k = occ.i[o].astype(np.int64) * ny + occ.j[o]
    a, b = o[:-1], o[1:]
    touch = (k[:-1] == k[1:]) & (np.abs(occ.zlo[b] - occ.zhi[a]) <= tol) & (occ.tow[a] != occ.tow[b])
    nt = spec.topology.n_tows

    def ids(ta, tb, ci, cj):
        lo, hi = np.minimum(ta, tb).astype(np.int64), np.maximum(ta, tb).astype(np.int64)
        return np.unique(((lo * nt + hi) * len(spec.x) + ci) * ny + cj)

    found = ids(occ.tow[a][touch], occ.tow[b][touch], occ.i[a][touch], occ.j[a][touch])
    c = spec.contacts[spec.contacts[:, 4] == 1].astype(np.int64)
    tagged = ids(c[:, 0], c[:, 1], c[:, 2], c[:, 3])
    return int(len(np.setdiff1d(found, tagged))), int(len(np.setdiff1d(tagged, found))), int(len(tagged))


def _separated(spec) -> int:
    """Abutments whose two tows O^(z) puts on opposite sides of a third tow at the point.

    At such a point a tow of positive length lies between the two zero-length markers (one
    must be above it, the other below), so the two tows do not meet there and no shared facet
    (Fig. 7(b)) can exist: :func:`textile_dsl.export.facets.abutment_facets` leaves them out.
    """
    c = spec.contacts[spec.contacts[:, 4] == 0].astype(np.int64)
    if len(c) == 0:
        return 0
    occ = spec.occ
    ny = len(spec.y)
    Oz = spec.topology.Oz
    key = occ.i.astype(np.int64) * ny + occ.j
    order = np.argsort(key, kind="stable")
    ks = key[order]
    pt = c[:, 2] * ny + c[:, 3]
    s0, s1 = np.searchsorted(ks, pt, "left"), np.searchsorted(ks, pt, "right")
    n = 0
    for k in range(len(c)):
        r = order[s0[k] : s1[k]]
        ta, tb = c[k, 0], c[k, 1]
        ra, rb = r[occ.tow[r] == ta], r[occ.tow[r] == tb]
        if len(ra) == 0 or len(rb) == 0:
            continue
        za = min(occ.zlo[ra[0]], occ.zlo[rb[0]])
        zb = max(occ.zhi[ra[0]], occ.zhi[rb[0]])
        for q in r:
            t = occ.tow[q]
            if t in (ta, tb) or occ.zhi[q] - occ.zlo[q] <= 1e-12:
                continue
            if occ.zhi[q] > za and occ.zlo[q] < zb and Oz[ta, t] != 0 and Oz[ta, t] == -Oz[tb, t]:
                n += 1
                break
    return n


def _run(job):
    name, seeds = job
    import textile_dsl
    from textile_dsl.export.mesh import build_mesh
    from textile_dsl.export.overlap import solid_overlaps
    from textile_dsl.generator import PROCEDURES
    from textile_dsl.generator.verify import check_occupancy

    topo = textile_dsl.compile(textile_dsl.load(name))
    Oz = topo.Oz
    genus = np.asarray(topo.genus)
    tot = dict.fromkeys(FIELDS, 0)
    depth = 0.0
    worst = None
    t0 = time.process_time()
    for s in seeds:
        sp = textile_dsl.generate(topo, rng=s, procedure=PROCEDURES[s % len(PROCEDURES)])
        o = sp.occ
        chk = check_occupancy(o.tow, o.i, o.j, o.zlo, o.zhi, Oz, genus, len(sp.y))
        unt, apart, ntag = _untagged(sp)
        mesh = build_mesh(sp)
        r = solid_overlaps(mesh)
        row = {
            "specimens": 1,
            "records": len(o),
            "zero_length": int(np.count_nonzero((o.zhi - o.zlo) <= 1e-12)),
            "pairs": chk.cohabited_pairs,
            "overlaps": chk.overlaps,
            "order_errors": chk.order_errors,
            "zero_length_errors": chk.zero_length_errors,
            "contacts": ntag,
            "untagged": unt,
            "tagged_apart": apart,
            "abutments": int(np.count_nonzero(sp.contacts[:, 4] == 0)),
            "separated": _separated(sp),
            "facets": mesh.facets,
            "samples": r.samples,
            "element_overlaps": r.overlapping,
            "dropped_wedges": mesh.dropped_wedges,
        }
        for k, v in row.items():
            tot[k] += int(v)
        if r.max_depth > depth:
            depth, worst = r.max_depth, s
        if chk.overlaps or chk.order_errors or unt or apart or r.overlapping:
            worst = s if worst is None else worst
    return name, tot, depth, worst, time.process_time() - t0


def main(argv=None) -> int:
    from textile_dsl._util import bundled_names

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=1000, help="seeds per architecture (default 1000)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--only", nargs="*", help="architectures (bundled names or files); default all")
    args = ap.parse_args(argv)
    names = args.only or [*bundled_names(), *([str(DENSE)] if DENSE.exists() else [])]
    chunk = 50
    jobs = [
        (n, list(range(s0, min(s0 + chunk, args.seeds)))) for n in names for s0 in range(0, args.seeds, chunk)
    ]
    start = time.perf_counter()
    load0 = os.getloadavg()
    print(
        f"audit_contacts: {len(names)} architectures x {args.seeds} seeds "
        f"(procedures in turn), {args.workers} processes; "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC, load {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"{platform.python_version()}",
        flush=True,
    )
    per = {n: [dict.fromkeys(FIELDS, 0), 0.0, None, 0.0] for n in names}
    done = dict.fromkeys(names, 0)
    n_jobs = dict.fromkeys(names, 0)
    for n, _ in jobs:
        n_jobs[n] += 1
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as ex:
        for name, tot, depth, worst, cpu in ex.map(_run, jobs):
            acc = per[name]
            for k, v in tot.items():
                acc[0][k] += v
            if depth > acc[1]:
                acc[1], acc[2] = depth, worst
            acc[3] += cpu
            done[name] += 1
            if done[name] == n_jobs[name]:
                t = acc[0]
                label = Path(name).stem + " (tests/data)" if name.endswith(".tex") else name
                print(
                    f"{label:34s} {t['specimens']:5d} specimens {t['records']:10d} records "
                    f"({t['zero_length']} zero-length, {t['abutments']} abutments, {t['separated']} separated by a tow, "
                    f"{t['facets']} facets) | "
                    f"grid points: {t['overlaps']} overlaps, {t['order_errors']} order errors "
                    f"({t['zero_length_errors']} zero-length) in {t['pairs']} pairs | "
                    f"contacts: {t['contacts']} tagged, {t['untagged']} untagged, {t['tagged_apart']} apart | "
                    f"elements: {t['element_overlaps']} overlapping of {t['samples']} samples, "
                    f"max depth {acc[1]:.3g} mm, {t['dropped_wedges']} wedges left out | {acc[3]:.0f} s cpu",
                    flush=True,
                )
    T = dict.fromkeys(FIELDS, 0)
    for acc in per.values():
        for k, v in acc[0].items():
            T[k] += v
    bad = T["overlaps"] + T["order_errors"] + T["untagged"] + T["tagged_apart"] + T["element_overlaps"]
    load1 = os.getloadavg()
    print(
        f"TOTAL {T['specimens']} specimens, {T['records']} records ({T['zero_length']} zero-length), "
        f"{T['pairs']} cohabiting pairs, {T['samples']} element samples: "
        f"{T['overlaps']} interpenetrations and {T['order_errors']} order violations at grid points, "
        f"{T['element_overlaps']} interpenetrating samples inside elements, "
        f"{T['untagged']} untagged contacts of {T['contacts']}; "
        f"{T['abutments']} abutments ({T['separated']} separated by a tow), {T['facets']} facets, "
        f"{T['dropped_wedges']} wedges left out; "
        f"{time.perf_counter() - start:.0f} s wall, load {load1[0]:.2f}",
        flush=True,
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
