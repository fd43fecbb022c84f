"""The ``textile-dsl`` command line: check, compile, explain, generate, ensemble, calibrate, plot, WIF,
lsp, fmt.

Each subcommand lives in its own module exposing ``register(subparsers)``; the
handler it sets as ``func`` returns an exit code.  User errors
(:class:`~textile_dsl.errors.TextileError`) are printed without a traceback and
give a non-zero exit code.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys

from textile_dsl.errors import TextileError

__all__ = [
    "main",
    "build_parser",
    "single_threaded_blas",
    "COMMANDS",
    "COMMAND_MODULES",
    "BLAS_SINGLE_THREADED",
    "BLAS_THREAD_VARIABLES",
]

#: the commands, in the order ``--help`` lists them, and the module that registers each
COMMANDS = {
    "check": "check",
    "compile": "compile_cmd",
    "explain": "explain",
    "generate": "generate",
    "ensemble": "ensemble",
    "calibrate": "calibrate",
    "plot": "plot",
    "import-wif": "wif",
    "export-wif": "wif",
    "lsp": "lsp",
    "homogenize": "homogenize",
    "fmt": "fmt",
}
#: subcommand modules, in the order ``--help`` lists them
COMMAND_MODULES = tuple(dict.fromkeys(COMMANDS.values()))
#: the commands that run with the cyclic garbage collector paused: one-shot commands whose start-up
#: (imports of numpy and the package, the parser) creates ~10^5 long-lived objects that the collector
#: would otherwise traverse ~120 times, about 4 % of a unit cell's CPU (issue 13); not the long
#: runs (ensembles, calibration, homogenization) nor the language server
GC_PAUSED = frozenset({"check", "compile", "explain", "generate", "fmt", "import-wif", "export-wif", "plot"})


#: the one-shot commands that import numpy with one BLAS thread (:func:`single_threaded_blas`): their
#: only BLAS calls are on matrices of a few rows (z-ordering, trial tows, small mesh products)
BLAS_SINGLE_THREADED = GC_PAUSED - {"plot"}
#: the environment variables that size the BLAS thread pools numpy's libraries start when numpy is
#: imported (OpenBLAS reads them once, when it is loaded)
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_blas() -> bool:
    """Import numpy with one BLAS thread, for a one-shot command of this process (issue 13).

    numpy's OpenBLAS starts a pool of worker threads when it is loaded; on the project's 2-core
    machine starting them and their spinning cost 35-50 ms CPU of a unit cell's 0.4 s (and wall
    time when the cores are shared), while the one-shot commands make no BLAS call large enough
    to use a second thread (small matrices in the generator's z-ordering and trial tows).  This
    sets ``OPENBLAS_NUM_THREADS=1`` while numpy is imported and restores the environment at once,
    so child processes and an in-process caller's later work see what they saw before.  Does
    nothing when numpy is already imported, or when the user set any of
    :data:`BLAS_THREAD_VARIABLES`.  Returns True when numpy was imported with one thread.
    """
    if "numpy" in sys.modules or any(v in os.environ for v in BLAS_THREAD_VARIABLES):
        return False
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    try:
        import numpy  # noqa: F401
    finally:
        del os.environ["OPENBLAS_NUM_THREADS"]
    return True


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every command, or only of ``command`` (and its module's other commands).

    :func:`main` builds only the command the command line names: importing and registering all
    subcommand modules costs about 25 ms of a unit cell's 0.3 s (issue 13).  Without a known
    command (``--help``, ``--version``, a misspelt command) every command is registered.
    """
    from textile_dsl._version import __version__

    parser = argparse.ArgumentParser(
        prog="textile-dsl",
        description="Virtual textile composite specimens from .tex architecture files (Rinaldi et al. 2012).",
    )
    parser.add_argument("--version", action="version", version=f"textile-dsl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    modules = (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES
    for name in modules:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    command = argv[0] if argv and argv[0] in COMMANDS else None
    paused = command in GC_PAUSED and gc.isenabled()
    if paused:
        gc.disable()
    if command in BLAS_SINGLE_THREADED:
        single_threaded_blas()
    try:
        return _run(build_parser(command), argv)
    finally:
        if paused:  # an in-process caller (tests, scripts) gets its collector back
            gc.enable()


def _run(parser: argparse.ArgumentParser, argv: list[str]) -> int:
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TextileError as exc:
        print(exc.format(), file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # a file that cannot be read or written: the environment, not a bug
        where = f": {exc.filename}" if exc.filename else ""
        print(f"error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
