"""``textile-dsl generate``: one corrected virtual specimen from a ``.tex`` file (issue 3).

Example::

    textile-dsl generate angle_interlock --cells 1x1 --grid 120x60 --seed 7 -o specimen.npz

Several ``-o`` may be given; the format of each is chosen by its suffix
(:func:`textile_dsl.formats.registry.write_specimen`).  A one-line summary goes to
stdout; a progress bar goes to stderr only when stderr is a terminal.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from textile_dsl.cli.common import (
    add_specimen_size_args,
    parse_pair,
    resolve_architecture,
    specimen_size_from_args,
)
from textile_dsl.errors import OptionError

__all__ = ["register", "handler", "tune_allocator"]


def tune_allocator() -> bool:
    """Cheaper memory for this CLI process: fewer page faults, no transparent-huge-page compaction.

    The generator allocates and frees many arrays of one float per record.  With glibc's
    defaults each one above the mmap threshold is a fresh mapping whose pages fault in
    again, and numpy marks large arrays ``MADV_HUGEPAGE``, which makes the kernel compact
    memory synchronously when THP defrag is "madvise".  Both are costly in VMs (2-3x the wall
    time of a 100 x 100 mm panel, see docs/performance.md).  This raises glibc's
    M_MMAP_THRESHOLD / M_TRIM_THRESHOLD (as ``MALLOC_MMAP_THRESHOLD_=1073741824
    MALLOC_TRIM_THRESHOLD_=2147483647`` would) and turns numpy's huge-page advice off (as
    ``NUMPY_MADVISE_HUGEPAGE=0``), for this process only; the library does it only in the worker
    processes it starts itself (ensembles, :func:`textile_dsl.stats.ensemble.run_tasks`).
    Returns True when the glibc part applied, False otherwise.
    """
    try:
        import numpy as np

        for mod in ("numpy._core.multiarray", "numpy.core.multiarray"):
            fn = getattr(__import__(mod, fromlist=["_set_madvise_hugepage"]), "_set_madvise_hugepage", None)
            if fn is not None:
                fn(False)
                break
        del np
    except (ImportError, AttributeError):
        pass
    try:
        import ctypes

        # the process's own symbols, which hold the C library's: no ctypes.util.find_library,
        # which runs ldconfig in a subprocess (~30 ms CPU, up to 0.1 s wall); no mallopt, no tuning
        libc = ctypes.CDLL(None)
        M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
        ok = libc.mallopt(M_MMAP_THRESHOLD, 1 << 30) == 1
        ok &= libc.mallopt(M_TRIM_THRESHOLD, (1 << 31) - 1) == 1
        ok &= libc.mallopt(M_TOP_PAD, 1 << 28) == 1
        return bool(ok)
    except (OSError, AttributeError, ValueError):
        return False


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "generate",
        help="generate one virtual specimen",
        description="Generate one corrected virtual specimen (trial tows, edge retreat, z-ordering, "
        "smoothing) and write it.",
    )
    p.add_argument(
        "file", metavar="FILE", help="architecture .tex file or bundled name (e.g. angle_interlock)"
    )
    add_specimen_size_args(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--grid", metavar="NXxNY", default=None, help="grid points (default: 0.1 mm spacing)")
    g.add_argument("--spacing", metavar="MM", default=None, help="grid spacing in mm (default 0.1)")
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="random seed (same seed, same specimen bytes; default: a fresh seed, printed)",
    )
    p.add_argument(
        "--procedure",
        choices=("markov", "smoothed", "cross-correlated"),
        default="markov",
        help="how trial deviations are made (default markov)",
    )
    p.add_argument(
        "--periodic",
        action="store_true",
        help="periodic-deviation specimen: the stochastic deviations of every tow wrap around the specimen (needs whole cells), so periodic boundary conditions are exact",
    )
    p.add_argument(
        "--keep-trial", action="store_true", help="also store the uncorrected trial tows (trial_*)"
    )
    p.add_argument(
        "-o",
        "--output",
        action="append",
        default=None,
        metavar="PATH",
        help="output file; format from the suffix (.npz .vtu .msh .inp .vti .npy .csv .json .stl .html); "
        "repeatable",
    )
    p.add_argument(
        "-O",
        "--export-option",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="option for the mesh/voxel writers, e.g. hex_type=C3D8R (.inp), smooth_edges=true "
        "(meshes), nz=40 (voxels), compress=deflate (.npz; stored by default); each option goes to the outputs whose writer accepts it, "
        "and one that no output accepts is an error; repeatable (see docs/formats.md)",
    )
    p.add_argument(
        "--no-check",
        action="store_true",
        help="generate even if the topology checker finds violations (one-crossover rule, "
        "stacking cycles, geometry contradicting the crossings); by default they stop "
        "generate with exit code 1, as 'textile-dsl check' reports them",
    )
    p.set_defaults(func=handler)


def parse_export_options(items: list[str] | None) -> dict:
    """``["nz=40", "smooth_edges=true", "hex_type=C3D8R"]`` -> ``{"nz": 40, "smooth_edges": True, ...}``."""
    options: dict = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key.isidentifier():
            raise OptionError(f"--export-option must look like KEY=VALUE (e.g. hex_type=C3D8R), not {item!r}")
        text = text.strip()
        value: object
        if text.lower() in ("true", "yes", "on"):
            value = True
        elif text.lower() in ("false", "no", "off"):
            value = False
        else:
            try:
                value = int(text)
            except ValueError:
                try:
                    value = float(text)
                except ValueError:
                    value = text
        options[key] = value
    return options


def _spacing(text):
    try:
        h = float(text)
    except ValueError:
        raise OptionError(f"--spacing must be a number of mm, not {text!r}") from None
    if not h > 0:
        raise OptionError(f"--spacing must be positive, not {text!r}")
    return h


def handler(args) -> int:
    from textile_dsl.api import load
    from textile_dsl.formats.registry import route_options, supported_suffixes, write_specimens
    from textile_dsl.generator import generate
    from textile_dsl.topology.compiler import compile_topology

    outputs = args.output or []
    if not outputs:
        raise OptionError("no output: give at least one -o PATH (e.g. -o specimen.npz)")
    from pathlib import Path

    export_options = parse_export_options(args.export_option)
    for o in outputs:  # fail before generating anything
        if Path(o).suffix.lower() not in supported_suffixes():
            raise OptionError(
                f"cannot write {o!r}: unknown output suffix; use one of {', '.join(supported_suffixes())}"
            )
    per_output = route_options(outputs, export_options)  # each writer gets the options it knows
    if args.seed is not None and args.seed < 0:
        raise OptionError(f"--seed must be a non-negative integer, not {args.seed}")
    if args.seed is None:  # a fresh seed, printed and stored, so that the run can be repeated
        import secrets

        args.seed = secrets.randbelow(2**63)
    kw: dict[str, Any] = {}
    if args.grid:
        kw["grid"] = parse_pair(args.grid, "--grid", integer=True)
    elif args.spacing is not None:
        kw["spacing"] = _spacing(args.spacing)
    t0 = time.perf_counter()
    tune_allocator()
    arch = load(resolve_architecture(args.file))
    topo = compile_topology(arch, **specimen_size_from_args(args))
    if not args.no_check:  # a specimen of an invalid textile is meaningless: refuse, as `check` would
        from textile_dsl.topology.check import check_topology

        report = check_topology(topo)
        if report.errors:
            print(report.format(max_per_rule=5), file=sys.stderr)
            print(
                f"error: {arch.name}: the topology is invalid ({len(report.errors)} violation(s)); nothing "
                "was generated (fix the file, or use --no-check to generate anyway)",
                file=sys.stderr,
            )
            return 1
    if args.procedure == "cross-correlated" and not arch.correlations:
        print(
            f"note: {arch.name} has no 'correlation' rules; the cross-correlated procedure is the "
            "same as markov for it",
            file=sys.stderr,
        )
    bar = None
    callback = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=100, desc="generate", file=sys.stderr, leave=False, unit="%")

        def callback(stage, fraction):
            bar.set_postfix_str(stage)
            bar.update(int(round(100 * fraction)) - bar.n)

    try:
        spec = generate(
            topo,
            rng=args.seed,
            procedure=args.procedure,
            keep_trial=args.keep_trial,
            callback=callback,
            periodic=args.periodic,
            **kw,
        )
    finally:
        if bar is not None:
            bar.close()
    # a conformal model exists only if a writer imported its module: not imported for the others
    conformal = sys.modules.get("textile_dsl.export.conformal")
    extra = ""
    for res in write_specimens(outputs, spec, per_output):  # all or nothing
        if not extra and conformal is not None and isinstance(res, conformal.ConformalModel):
            st_c = res.stats
            extra = (
                f"; conformal model {st_c['elements']} wedges ({st_c['pyramids']} pyramids, "
                f"{st_c['tetrahedra']} tetrahedra as collapsed wedges), tow volume fraction "
                f"{1.0 - res.volume_fractions()['matrix']:.3f}"
            )
        elif not extra and hasattr(res, "tow_volumes") and hasattr(res, "n_elements"):  # a TowMesh
            sm = res.summary()
            extra = (
                f"; mesh {sm['hexahedra']} hexahedra + {sm['wedges']} wedges, tow volume "
                f"{sm['tow_volume_mm3']:.4g} mm3 = {sm['tow_volume_fraction_of_bounding_box']:.3f} of its box"
            )
        elif not extra and hasattr(res, "volume_fraction"):  # a VoxelImage
            extra = f"; voxel tow volume fraction {res.volume_fraction():.3f}"
    st = spec.stats
    assert st is not None  # the generator always reports
    nx, ny = st.grid
    print(
        f"{arch.name} (seed {spec.seed}): {st.tows} tows, {st.occupied_points} occupied points "
        f"({st.records} records) on {nx}x{ny}, corrections: {st.edge_retreat_rows} edge-retreat rows, "
        f"{st.zorder_points} z-ordering points, {st.smoothing_points_recorrected} smoothing re-corrections"
        f"{extra}; {time.perf_counter() - t0:.2f} s -> {', '.join(outputs)}"
    )
    if st.cycle_points:  # broken by the generator (step 4a); many of them mean a bad file
        print(
            f"note: the O^(z) orderings formed a cycle at {st.cycle_points} grid point(s), broken by the "
            f"generator (docs/method.md, step 4a); a few come from edge slivers, many mean that the "
            f"file's crossing rules are cyclic: 'textile-dsl check {args.file}' tests them",
            file=sys.stderr,
        )
    return 0
