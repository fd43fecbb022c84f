"""``textile-dsl ensemble``: generate N specimens, measure them, write the report (issue 5).

Example::

    textile-dsl ensemble angle_interlock -n 200 --cells 1x1 --grid 120x60 --seed 0 -o out/ --procedure all
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from textile_dsl.cli.common import (
    add_specimen_size_args,
    parse_pair,
    resolve_architecture,
    specimen_size_from_args,
)
from textile_dsl.errors import OptionError

__all__ = ["register", "add_run_args", "progress_bar", "grid_kwargs", "executor_kwargs"]


def add_run_args(p: argparse.ArgumentParser) -> None:
    """Options shared by ``ensemble`` and ``calibrate``."""
    p.add_argument("file", metavar="FILE", help="architecture .tex file or bundled name")
    p.add_argument("-n", type=int, default=200, help="specimens in the ensemble (default 200)")
    add_specimen_size_args(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--grid", metavar="NXxNY", help="grid points of each specimen (default: 0.1 mm spacing)")
    g.add_argument("--spacing", type=float, metavar="MM", help="grid spacing in mm")
    p.add_argument("--seed", type=int, default=0, help="root seed (SeedSequence(seed).spawn(n); default 0)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        default=None,
        help="run on a Dask distributed cluster instead of local processes",
    )
    p.add_argument(
        "--quiet", action="store_true", help="no progress bar (there is none when stderr is not a terminal)"
    )


def grid_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    if getattr(args, "grid", None):
        return {"grid": parse_pair(args.grid, "--grid", integer=True)}
    if getattr(args, "spacing", None) is not None:
        if not args.spacing > 0:
            raise OptionError(f"--spacing must be positive, not {args.spacing}")
        return {"spacing": float(args.spacing)}
    return {}


def executor_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """``workers=`` and ``scheduler=`` for the library, with ``--workers``/``--scheduler`` checked."""
    workers, scheduler = getattr(args, "workers", None), getattr(args, "scheduler", None)
    if workers is not None and workers < 1:
        raise OptionError(f"--workers must be at least 1, not {workers}")
    if scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise OptionError("--scheduler needs the 'dask' extra: pip install 'textile-dsl[dask]'")
    return {"workers": workers, "scheduler": scheduler}


def progress_bar(desc: str, quiet: bool) -> tuple[Callable[[int, int], None] | None, Callable[[], None]]:
    """A (callback, close) pair drawing a tqdm bar from the library's ``callback(done, total)``.

    No bar with ``quiet`` or when stderr is not a terminal (logs, CI), as ``generate`` does.
    """
    if quiet or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    state: dict[str, Any] = {"bar": None}

    def cb(done: int, total: int) -> None:
        if state["bar"] is None:
            state["bar"] = tqdm(total=total, desc=desc, unit="specimen", file=sys.stderr, leave=True)
        state["bar"].update(done - state["bar"].n)

    def close() -> None:
        if state["bar"] is not None:
            state["bar"].close()
            state["bar"] = None

    return cb, close


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    p = subparsers.add_parser(
        "ensemble",
        help="generate an ensemble, measure its statistics, write a report",
        description="Generate N virtual specimens, measure every tow section as uCT data "
        "are measured (reference-period collation), and write report.json, "
        "report.md and pictures (Table 4, Figs. 12, 13, B.1 of Rinaldi et al.).",
    )
    add_run_args(p)
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--save-specimens", action="store_true", help="write DIR/specimen_NNN.npz for every specimen"
    )
    p.add_argument(
        "--procedure",
        default="markov",
        choices=["markov", "smoothed", "cross-correlated", "all"],
        help="generator procedure(s) (default markov)",
    )
    p.add_argument(
        "--periodic",
        action="store_true",
        default=None,  # absent: not in the report's options
        help="periodic-deviation specimens: the deviations of every tow wrap around the specimen "
        "(needs whole cells; the homogenization's periodic conditions are then exact)",
    )
    p.add_argument(
        "--size-study",
        metavar="NXxNY,...",
        default=None,
        help="also measure the RMSD spread for these specimen sizes (W^-1/2 narrowing)",
    )
    p.add_argument(
        "--size-study-n", type=int, default=50, help="specimens per size in the size study (default 50)"
    )
    h = p.add_argument_group("effective properties (issue 11, docs/homogenization.md)")
    h.add_argument(
        "--homogenize",
        action="store_true",
        help="also homogenize every specimen (FFT) and report the distribution of each effective constant",
    )
    hv = h.add_mutually_exclusive_group()
    hv.add_argument("--voxels", metavar="NXxNYxNZ", default=None, help="voxel counts per specimen")
    hv.add_argument("--voxel-size", metavar="MM", type=float, default=None, help="voxel size (default 0.1)")
    h.add_argument("--materials", metavar="JSON", default=None, help="materials (default: the bundled ones)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from textile_dsl.api import load
    from textile_dsl.cli.generate import tune_allocator
    from textile_dsl.generator import PROCEDURES
    from textile_dsl.plots.ensemble import report_figures
    from textile_dsl.stats.ensemble import run_ensemble
    from textile_dsl.stats.report import comparison_rows, write_report
    from textile_dsl.stats.size_study import size_study
    from textile_dsl.topology.compiler import compile_topology

    if args.n < 1:
        raise OptionError(f"-n must be at least 1, not {args.n}")
    tune_allocator()  # this process generates (one worker) and collates; the workers tune their own
    ek = executor_kwargs(args)
    arch = load(resolve_architecture(args.file))
    topo = compile_topology(arch, **specimen_size_from_args(args))
    gk = grid_kwargs(args)
    hom = _homogenize_options(args, topo)  # checked before anything is generated
    procs = list(PROCEDURES) if args.procedure == "all" else [args.procedure]
    out = Path(args.output)
    runs = {}
    for proc in procs:
        cb, close = progress_bar(proc, args.quiet)
        save = (
            out / "specimens" / proc
            if args.save_specimens and len(procs) > 1
            else (out if args.save_specimens else None)
        )
        try:
            res = run_ensemble(
                topo,
                args.n,
                seed=args.seed,
                procedure=proc,
                keep_trial=True,
                save_dir=save,
                callback=cb,
                periodic=bool(args.periodic),
                **gk,
                **ek,
            )
        finally:
            close()
        runs[proc] = {"result": res, "collation": res.collate(), "trial": res.collate(trial=True)}
    study = None
    if args.size_study:
        sizes = [parse_pair(s, "--size-study", integer=True) for s in args.size_study.split(",") if s.strip()]
        cb, close = progress_bar("size study", args.quiet)
        try:
            study = size_study(
                arch,
                sizes,
                n=args.size_study_n,
                seed=args.seed,
                procedure=procs[0],
                callback=cb,
                spacing=gk.get("spacing"),
                **ek,
            )
        finally:
            close()
    meta = {"file": str(resolve_architecture(args.file))}
    meta.update(
        {k: v for k, v in vars(args).items() if k not in ("func", "file", "command") and v is not None}
    )
    figs = report_figures(out, arch, runs, study=study)
    write_report(
        out, arch, runs, study=study, meta=meta, figures=figs.procedures, study_figure=figs.narrowing
    )
    for proc, run_ in runs.items():
        res = run_["result"]
        took = (
            f"{res.elapsed:.1f}" if res.elapsed >= 1 else f"{res.elapsed:.2g}"
        )  # not "0.0 s" for small runs
        print(
            f"{proc}: {res.n} specimens ({res.grid[0]}x{res.grid[1]}) in {took} s; "
            f"report in {out / 'report.md'}"
        )
        for r in comparison_rows(run_["collation"], arch):
            se = r["sigma_err"]
            ze = r["zeta_err"]
            print(
                f"  {r['genus']:>12s} {r['variable']:<6s} sigma {r['sigma']:.4g} "
                f"({'n/a' if se is None else f'{se:+.1%}'})  zeta {r['zeta'] if r['zeta'] is None else round(r['zeta'], 3)} "
                f"({'n/a' if ze is None else f'{ze:+.1%}'})"
            )
    if hom is not None:
        _homogenize(args, topo, out, procs[0], gk, ek, hom)
    return 0


def _homogenize_options(args: argparse.Namespace, topo: Any) -> dict[str, Any] | None:
    if not args.homogenize:
        if args.voxels or args.voxel_size is not None or args.materials:
            raise OptionError("--voxels, --voxel-size and --materials go with --homogenize")
        return None
    from textile_dsl.analysis.homogenize import resolve_materials
    from textile_dsl.export.voxel_model import parse_voxels, whole_cells

    if not whole_cells(topo.cells):
        raise OptionError(
            f"--homogenize needs whole unit cells (periodic boundary conditions), not {topo.cells[0]:g} x "
            f"{topo.cells[1]:g}; use --cells"
        )
    voxels = parse_voxels(args.voxels) if args.voxels else None
    voxel_size = None if voxels else (args.voxel_size if args.voxel_size is not None else 0.1)
    mats = resolve_materials(args.materials, topo.architecture)
    return {"voxels": voxels, "voxel_size": voxel_size, "materials": mats}


def _homogenize(
    args: argparse.Namespace, topo: Any, out: Path, procedure: str, gk: dict, ek: dict, hom: dict
) -> None:
    from textile_dsl.plots.homogenization import save_constants_figure
    from textile_dsl.stats.homogenization import homogenize_ensemble, write_homogenization

    cb, close = progress_bar("homogenize", args.quiet)
    try:
        res = homogenize_ensemble(
            topo,
            args.n,
            seed=args.seed,
            procedure=procedure,
            callback=cb,
            periodic=bool(args.periodic),
            **hom,
            **gk,
            **ek,
        )
    finally:
        close()
    save_constants_figure(res, out / "homogenization.png")
    write_homogenization(out, res, figure="homogenization.png")
    with open(out / "report.md", "a", encoding="utf-8") as fh:  # the report gains the section
        fh.write("\n" + res.markdown(figure="homogenization.png"))
    s = res.summary()
    print(
        f"homogenize: {res.n} specimens in {res.elapsed:.1f} s; "
        + ", ".join(f"{k} {s[k]['mean']:.4g} +- {s[k]['std']:.2g}" for k in ("E1", "E2", "E3", "G12"))
        + f" MPa; {out / 'homogenization.md'}"
    )
