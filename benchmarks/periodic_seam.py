"""Seam of periodic-deviation specimens across the marching faces, against open chains (issue 11).

For every tow of a one-cell specimen, the z centre of each section (thickness-weighted, from the
corrected records) less the genus' systematic z profile; the jump of that residual across the
marching face (last row of a tow to the first row of the tow that continues it on the torus, itself
for a tow along a grid axis) against the jump between neighbouring interior rows, RMS over tows and
seeds, in um.  Sections touching a side face (first or last column: a centroid of a cut piece) are
left out.  Figures: docs/homogenization.md ("What is exact, what is not").

Usage: python benchmarks/periodic_seam.py [--seeds 4] [NAME ...]
"""

from __future__ import annotations

import argparse

import numpy as np

import textile_dsl
from textile_dsl._util import bundled_names
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.trial import periodic_loops, tow_geometry


def residuals(spec, topo, g):
    """Per tow: the z centre residual of each marching row (NaN where absent or at a side face)."""
    o = spec.occ
    out = []
    for m in range(topo.n_tows):
        ax, rows, s, _, _, _ = tow_geometry(topo, g, m)
        sel = o.tow == m
        r = (o.i if ax == 0 else o.j)[sel]
        c = (o.j if ax == 0 else o.i)[sel]
        lo, hi = o.zlo[sel], o.zhi[sel]
        n, nc = len(rows), (g.ny if ax == 0 else g.nx)
        area = np.bincount(r, hi - lo, minlength=n)
        mom = np.bincount(r, 0.5 * (hi * hi - lo * lo), minlength=n)
        edge = np.zeros(n, bool)
        edge[r[(c == 0) | (c == nc - 1)]] = True
        ok = (area > 1e-9) & ~edge
        zs = topo.genus_of(m).profile("z")(s - float(topo.tow_phase[m]))
        out.append(np.where(ok, mom / np.where(ok, area, 1.0) - zs, np.nan))
    return out


def seam(name: str, periodic: bool, seeds) -> tuple[float, float, int]:
    """(RMS face jump, RMS interior jump) in um and the number of face jumps."""
    topo = textile_dsl.compile(textile_dsl.load(name), cells=(1, 1))
    g = make_grid(topo.size)
    loops = periodic_loops(topo, g)
    face, inner = [], []
    for sd in seeds:
        res = residuals(textile_dsl.generate(topo, rng=sd, periodic=periodic), topo, g)
        for m in range(topo.n_tows):
            inner.append(np.diff(res[m]))
            pos = (int(loops.position[m][-1]) + 1) % int(loops.length[m])
            for m2 in range(topo.n_tows):  # the tow(s) continuing tow m past its last row
                if (
                    topo.genus[m2] == topo.genus[m]
                    and loops.loop[m2] == loops.loop[m]
                    and int(loops.position[m2][0]) == pos
                ):
                    face.append(res[m2][0] - res[m][-1])
    f, i = np.array(face), np.concatenate(inner)
    f, i = f[np.isfinite(f)], i[np.isfinite(i)]
    return float(np.sqrt(np.mean(f**2)) * 1e3), float(np.sqrt(np.mean(i**2)) * 1e3), len(f)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("names", nargs="*")
    a = ap.parse_args()
    seeds = range(a.seeds)
    print("| architecture | periodic: face | interior | open chains: face | interior | face jumps |")
    print("|---|---|---|---|---|---|")
    for name in a.names or bundled_names():
        fp, ip, n = seam(name, True, seeds)
        fo, io, _ = seam(name, False, seeds)
        print(f"| {name} | {fp:.2f} | {ip:.2f} | {fo:.2f} | {io:.2f} | {n} |", flush=True)


if __name__ == "__main__":
    main()
