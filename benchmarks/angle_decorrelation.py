"""Where the corrections decorrelate the section angle (issue 12): statistics after every step.

    .venv/bin/python benchmarks/angle_decorrelation.py [FILE] [-n 100] [--seed 2026] [--workers 2]
        [--variables angle,z] [--rule rigid|paper]

Runs the generator's steps one by one (the same functions, in the order of
``textile_dsl.generator.pipeline.generate``) on ``n`` one-cell specimens of FILE (default the
bundled ``angle_interlock_calibrated``), measures the sections after each step exactly as the
ensemble does (``section_statistics`` on the records of that stage) and prints, per genus and
variable (default the angle), sigma and zeta after: the discretised trial tows, edge retreat, the
O^(z) cycle breaking, the z-ordering and the smoothing (the final specimen); the RMS change of
the section angle each step makes; and, per genus, the sections and records each step touches (a
record moved by more than 1e-9 mm, appeared or vanished).  ``--rule paper`` runs step 4 as the
point-wise re-stacking of Section 3.4(b) alone (the generator before issue 12's rigid sections),
``rigid`` as the generator does (:mod:`textile_dsl.generator.section_shift`).  Every stage after
the z-ordering is checked for interpenetration and O^(z) errors.

The figures are recorded in docs/validation.md.  Nothing here is timed.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import textile_dsl
from textile_dsl.generator.cycles import break_cycles
from textile_dsl.generator.discretize import discretize
from textile_dsl.generator.edge_retreat import edge_retreat
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.section_shift import zorder_sections
from textile_dsl.generator.smoothing import smooth_surfaces
from textile_dsl.generator.specimen import Occupancy, Specimen
from textile_dsl.generator.trial import trial_sections
from textile_dsl.generator.verify import check_occupancy
from textile_dsl.generator.zorder import zorder
from textile_dsl.stats.calibration import targets_of
from textile_dsl.stats.collation import collate
from textile_dsl.stats.ensemble import specimen_seeds
from textile_dsl.stats.sections import SectionStats, nominal_sections, section_statistics

STAGES = ("trial", "edge_retreat", "cycles", "zorder", "smoothing")


def _occ(rec, g) -> Occupancy:
    key = (rec.tow.astype(np.int64) * g.nx + rec.i) * g.ny + rec.j
    o = np.argsort(key)
    return Occupancy(rec.tow[o], rec.i[o], rec.j[o], rec.zlo[o].copy(), rec.zhi[o].copy())


def _stages(topo, g, ss, procedure="markov", rule="rigid"):
    """The records after each step (the pipeline's calls, in its order)."""
    nt = topo.n_tows
    genus = np.asarray(topo.genus, dtype=np.int64)
    Oz = topo.Oz.astype(np.int8, copy=False) if isinstance(topo.Oz, np.ndarray) else topo.Oz
    Orho = topo.Orho.astype(np.int8, copy=False) if isinstance(topo.Orho, np.ndarray) else topo.Orho
    out = {}
    sec, _ = trial_sections(topo, g, ss, procedure=procedure)
    rec = discretize(sec, g, nt)
    out["trial"] = _occ(rec, g)
    rec, _abut, _ = edge_retreat(rec, genus, Orho)
    out["edge_retreat"] = _occ(rec, g)
    rec, info = break_cycles(rec, Oz, g.ny)
    _key, groups = info.pop("groups")
    out["cycles"] = _occ(rec, g)
    if rule == "paper":  # the point-wise centre-of-mass rule of Section 3.4(b) alone
        rec.zlo, rec.zhi, _ = zorder(rec.zlo, rec.zhi, rec.tow, None, Oz, genus, groups=groups, copy=False)
    else:  # the generator's step 4 (rigid sections, blocks anchored on the thinnest)
        zorder_sections(rec, Oz, genus, groups)
    out["zorder"] = _occ(rec, g)
    chk = check_occupancy(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, Oz, genus, g.ny, groups=groups)
    assert chk.overlaps == 0 and chk.order_errors == 0, chk
    sys_z = (sec.values[1] - sec.deviation[1])[rec.rec_sec]
    smooth_surfaces(rec, sys_z, None, topo, g, groups=groups)
    out["smoothing"] = _occ(rec, g)
    return out


def _touched(a: Occupancy, b: Occupancy, topo, g):
    """Per genus: sections (tow, line) and records that differ between stage a and stage b."""
    ka = (a.tow.astype(np.int64) * g.nx + a.i) * g.ny + a.j
    kb = (b.tow.astype(np.int64) * g.nx + b.i) * g.ny + b.j
    common, ia, ib = np.intersect1d(ka, kb, return_indices=True)
    # moved by more than 1e-9 mm (edge retreat rewrites every interval from its mid-point and
    # length, which changes the last bits of the ones it does not dilate)
    chg = (np.abs(a.zlo[ia] - b.zlo[ib]) > 1e-9) | (np.abs(a.zhi[ia] - b.zhi[ib]) > 1e-9)
    keys = np.concatenate([common[chg], np.setdiff1d(ka, kb), np.setdiff1d(kb, ka)])
    tow = keys // (g.nx * g.ny)
    i = (keys // g.ny) % g.nx
    j = keys % g.ny
    ax = np.asarray(topo.tow_axis)[tow]
    line = np.where(ax == 0, i, j)
    gen = np.asarray(topo.genus)[tow]
    secs = np.unique(tow * 10000 + line)
    return gen, secs // 10000, keys


def _one(args):
    path, k, ss, cells, rule = args
    topo = textile_dsl.compile(textile_dsl.load(path), cells=cells)
    g = make_grid(topo.size, spacing=0.1)
    occs = _stages(topo, g, ss, rule=rule)
    out = {}
    nom = None
    for st, occ in occs.items():
        spec = Specimen(topology=topo, x=g.x, y=g.y, occ=occ)
        nom = nom or nominal_sections(topo, spec.x, spec.y, spec.spacing)
        out[st] = section_statistics(spec, specimen_index=k, nominal=nom)
    # sections / records touched per step, per genus
    touch = {}
    genus = np.asarray(topo.genus)
    for a, b in zip(STAGES[:-1], STAGES[1:]):
        ka = occs[a]
        kb = occs[b]
        _gen, sec_tow, keys = _touched(ka, kb, topo, g)
        touch[b] = (
            np.bincount(genus[sec_tow], minlength=len(topo.genus_names)),
            np.bincount(genus[keys // (g.nx * g.ny)], minlength=len(topo.genus_names)),
        )
    return k, out, touch


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?", default="angle_interlock_calibrated")
    ap.add_argument("-n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variables", default="angle")
    ap.add_argument(
        "--rule",
        choices=("rigid", "paper"),
        default="rigid",
        help="step 4 as the generator runs it (rigid sections), or the point-wise rule alone",
    )
    a = ap.parse_args(argv)
    topo = textile_dsl.compile(textile_dsl.load(a.file), cells=(1, 1))
    seeds = specimen_seeds(a.seed, a.n)
    jobs = [(a.file, k, ss, (1, 1), a.rule) for k, ss in enumerate(seeds)]
    if a.workers > 1:
        with ProcessPoolExecutor(a.workers) as ex:
            res = list(ex.map(_one, jobs, chunksize=max(1, a.n // (4 * a.workers))))
    else:
        res = [_one(j) for j in jobs]
    res.sort(key=lambda r: r[0])
    variables = tuple(a.variables.split(","))
    gnames = [str(x) for x in topo.genus_names]
    ng = len(gnames)
    n_sec = np.zeros(ng)
    st_final = SectionStats.concat([r[1]["smoothing"] for r in res])
    for gi in range(ng):
        n_sec[gi] = np.count_nonzero(st_final.genus == gi)
    cols = {}
    devs = {}
    for st in STAGES:
        s = SectionStats.concat([r[1][st] for r in res])
        col = collate(s, topo, variables=variables)
        cols[st] = col
        devs[st] = s
    targets = targets_of(topo.architecture)
    print(f"{a.file}: {a.n} one-cell specimens, seed {a.seed}, grid 0.1 mm, step 4: {a.rule}")
    print()
    print("| genus | variable | target σ | target ζ | " + " | ".join(f"{s} σ, ζ" for s in STAGES) + " |")
    print("|---|---|---|---|" + "---|" * len(STAGES))
    for gn in gnames:
        for v in variables:
            ts, tz = targets.get((gn, v), (float("nan"), float("nan")))
            cells = []
            for st in STAGES:
                gc = cols[st].genera[gn]
                cells.append(f"{gc.sigma[v]:.4g}, {gc.zeta[v]:.3g} ({gc.zeta[v] / tz - 1:+.0%})")
            print(f"| {gn} | {v} | {ts} | {tz} | " + " | ".join(cells) + " |")
    print()
    print("RMS change of the section angle (degrees) made by each step, over the sections of the genus:")
    print()
    print("| genus | " + " | ".join(STAGES[1:]) + " | trial -> final |")
    print("|---|" + "---|" * len(STAGES) + "")
    for gi, gn in enumerate(gnames):
        cells = []
        for s0, s1 in list(zip(STAGES[:-1], STAGES[1:])) + [(STAGES[0], STAGES[-1])]:
            A, B = devs[s0], devs[s1]
            ka = (A.specimen.astype(np.int64) * 100000 + A.tow) * 10000 + A.line
            kb = (B.specimen.astype(np.int64) * 100000 + B.tow) * 10000 + B.line
            _c, ia, ib = np.intersect1d(ka, kb, return_indices=True)
            sel = A.genus[ia] == gi
            dth = B.angle[ib][sel] - A.angle[ia][sel]
            cells.append(f"{np.sqrt(np.mean(dth**2)):.3f}")
        print(f"| {gn} | " + " | ".join(cells) + " |")
    print()
    print("Sections and records touched by each step (of the final sections / records of the genus):")
    print()
    print("| genus | sections | " + " | ".join(f"{s}: sections, records" for s in STAGES[1:]) + " |")
    print("|---|---|" + "---|" * (len(STAGES) - 1))
    for gi, gn in enumerate(gnames):
        cells = []
        for st in STAGES[1:]:
            ns = sum(int(r[2][st][0][gi]) for r in res)
            nr = sum(int(r[2][st][1][gi]) for r in res)
            cells.append(f"{ns / n_sec[gi]:.1%}, {nr}")
        print(f"| {gn} | {int(n_sec[gi])} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
