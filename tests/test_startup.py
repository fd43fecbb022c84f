"""Start-up (issue 13): heavy modules load only in the commands that use them (no timings here)."""

from __future__ import annotations

import subprocess
import sys

from textile_dsl.cli import COMMANDS, build_parser
from textile_dsl.generator import PROCEDURES

PROBE = """
import contextlib, io, sys
from textile_dsl.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        main(sys.argv[1:])
    except SystemExit:
        pass
heavy = ("networkx", "matplotlib", "meshio", "dask", "distributed", "tqdm")
print(" ".join(m for m in heavy + ("textile_dsl.generator",) if m in sys.modules))
"""


def _loaded(*argv: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_help_loads_neither_the_model_nor_the_generator():
    assert _loaded("--help") == set()


def test_generate_and_check_load_no_plotting_mesh_graph_or_cluster_module(tmp_path):
    assert _loaded("generate", "plain_weave", "--seed", "1", "-o", str(tmp_path / "s.npz")) == {
        "textile_dsl.generator",
    }
    assert "networkx" not in _loaded("check", "plain_weave")


def test_the_plot_commands_offer_the_generator_procedures():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, p in sub.choices.items():
        for a in p._actions:
            if a.dest == "procedure" and name != "ensemble":
                assert tuple(a.choices) == PROCEDURES, name


def _commands(parser):
    return list(next(a for a in parser._actions if a.dest == "command").choices)


def test_a_named_command_builds_only_its_module_and_help_lists_every_command(tmp_path):
    assert _commands(build_parser()) == list(COMMANDS)
    for name, module in COMMANDS.items():
        assert _commands(build_parser(name)) == [c for c, m in COMMANDS.items() if m == module]
    out = subprocess.run(
        [sys.executable, "-m", "textile_dsl", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert all(name in out for name in COMMANDS)
    probe = "import sys; from textile_dsl.cli import main; main(sys.argv[1:]); print(*sorted(sys.modules))"
    argv = ["generate", "plain_weave", "--seed", "1", "-o", str(tmp_path / "s.npz")]
    out = subprocess.run([sys.executable, "-c", probe, *argv], capture_output=True, text=True, check=True)
    cli = {m for m in out.stdout.split() if m.startswith("textile_dsl.cli.")}
    assert cli == {"textile_dsl.cli.generate", "textile_dsl.cli.common"}, cli


def test_one_shot_commands_give_the_collector_back_to_an_in_process_caller(tmp_path):
    import gc

    from textile_dsl.cli import GC_PAUSED, main

    assert "generate" in GC_PAUSED and "ensemble" not in GC_PAUSED and "lsp" not in GC_PAUSED
    assert gc.isenabled()
    assert main(["generate", "plain_weave", "--seed", "1", "-o", str(tmp_path / "s.npz")]) == 0
    assert gc.isenabled()
    assert main(["check", "no_such_architecture"]) != 0
    assert gc.isenabled()


BLAS_PROBE = """
import os, sys
from textile_dsl.cli import BLAS_THREAD_VARIABLES, main
main(sys.argv[1:])
import numpy  # already imported by the command
threads = len(os.listdir("/proc/self/task"))
print(threads, " ".join(v for v in BLAS_THREAD_VARIABLES if v in os.environ) or "-")
"""


def test_a_one_shot_command_imports_numpy_with_one_blas_thread_and_leaves_the_environment(tmp_path):
    import os

    import pytest

    if not os.path.isdir("/proc/self/task"):
        pytest.skip("no /proc to count threads")
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    }
    argv = ["generate", "plain_weave", "--seed", "1", "-o", str(tmp_path / "s.npz")]
    run = subprocess.run(
        [sys.executable, "-c", BLAS_PROBE, *argv], env=env, capture_output=True, text=True, check=True
    )
    threads, variables = run.stdout.split("\n")[-2].split()
    assert threads == "1" and variables == "-"  # no pool started; children see the user's environment
    # the same bytes as with the user's own setting (and as the golden files, made before this)
    env2 = {**env, "OPENBLAS_NUM_THREADS": "2"}
    run2 = subprocess.run(
        [sys.executable, "-c", BLAS_PROBE, *argv[:-1], str(tmp_path / "t.npz")],
        env=env2,
        capture_output=True,
        text=True,
        check=True,
    )
    assert run2.stdout.split("\n")[-2].split()[1] == "OPENBLAS_NUM_THREADS"  # the user's setting is kept
    assert (tmp_path / "s.npz").read_bytes() == (tmp_path / "t.npz").read_bytes()
