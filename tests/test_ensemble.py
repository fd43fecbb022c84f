"""Ensembles: identical results for 1, 2 workers and a Dask cluster; progress; saved specimens; CLI."""

import json

import numpy as np
import pytest

import textile_dsl
from textile_dsl.api import load
from textile_dsl.errors import OptionError
from textile_dsl.formats.npz import load_specimen
from textile_dsl.stats.ensemble import run_ensemble, specimen_rng, specimen_seeds, task_sizes
from textile_dsl.stats.sections import section_statistics

N = 6


@pytest.fixture(scope="module")
def topo():
    return textile_dsl.compile(load("plain_weave"), cells=(1, 1))


@pytest.fixture(scope="module")
def serial(topo):
    return run_ensemble(topo, N, seed=11, workers=1)


def same(a, b):
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a.arrays().values(), b.arrays().values()))


def test_seeds_are_spawned_children():
    kids = specimen_seeds(3, 4)
    assert [k.spawn_key for k in kids] == [(0,), (1,), (2,), (3,)]
    a = np.random.default_rng(kids[2]).random(3)
    assert np.array_equal(a, specimen_rng(3, 2).random(3))


def test_processes_match_serial(topo, serial, tmp_path):
    calls = []
    par = run_ensemble(
        topo, N, seed=11, workers=2, chunk=1, callback=lambda d, t: calls.append((d, t)), save_dir=tmp_path
    )
    assert par.executor == "processes" and serial.executor == "serial"
    assert same(serial.stats, par.stats) and same(serial.trial_stats, par.trial_stats)
    assert calls[-1] == (N, N) and [c[0] for c in calls] == sorted(c[0] for c in calls)
    assert sorted(p.name for p in tmp_path.glob("*.npz")) == [f"specimen_{k:03d}.npz" for k in range(N)]
    # a saved specimen re-measures to the ensemble's statistics
    sp = load_specimen(tmp_path / "specimen_004.npz")
    st = section_statistics(sp, specimen_index=4)
    sel = serial.stats.specimen == 4
    assert np.allclose(st.z, serial.stats.z[sel]) and np.allclose(st.xi, serial.stats.xi[sel])
    # different seeds give different ensembles; specimens of one ensemble differ from each other
    other = run_ensemble(topo, 2, seed=12, workers=1, keep_trial=False)
    assert not np.allclose(
        other.stats.z[other.stats.specimen == 0], serial.stats.z[serial.stats.specimen == 0]
    )
    assert not np.allclose(
        serial.stats.z[serial.stats.specimen == 0], serial.stats.z[serial.stats.specimen == 1]
    )


@pytest.mark.parametrize("n", [1, 2, 3, 7, 40, 200, 1001])
@pytest.mark.parametrize("workers", [1, 2, 3, 8])
def test_task_sizes_cover_the_items_large_tasks_first(n, workers):
    sizes = task_sizes(n, workers)
    assert sum(sizes) == n and min(sizes) >= 1
    assert sizes == sorted(sizes, reverse=True)  # the small tasks come last
    assert sizes[-1] <= 2 and sizes[0] <= -(-n // (2 * workers)) + 1  # no task holds a worker's share
    fixed = task_sizes(n, workers, chunk=3)
    assert sum(fixed) == n and all(s == 3 for s in fixed[:-1])


def test_default_tasks_match_serial(topo, serial):
    """The default (guided) tasks, each worker unpickling the topology once: serial's statistics."""
    par = run_ensemble(topo, N, seed=11, workers=2)
    assert same(serial.stats, par.stats) and same(serial.trial_stats, par.trial_stats)
    assert [i["records"] for i in par.info] == [i["records"] for i in serial.info]


def test_dask_local_cluster_matches_serial(topo, serial):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=2,
            processes=False,
            protocol="tcp",
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        res = run_ensemble(topo, N, seed=11, scheduler=client, chunk=2)
        assert res.executor == "dask"
        assert same(serial.stats, res.stats) and same(serial.trial_stats, res.trial_stats)
        # by address too (the CLI's --scheduler)
        res2 = run_ensemble(topo, 2, seed=11, scheduler=cluster.scheduler_address, keep_trial=False)
        assert same(serial.stats.select(serial.stats.specimen < 2), res2.stats)


def test_collated_ensemble_statistics(serial):
    col = serial.collate()
    warp = col["warp"]
    assert warp.n_sections == N * 2 * 40 and warp.n_phi == 40
    assert 0.01 < warp.sigma["xi"] < 0.04  # target 0.02 (6 specimens: loose)
    tcol = serial.collate(trial=True)
    assert tcol["warp"].curve_error("z") < 0.02 * tcol["warp"].thickness + 3 * 0.01 / np.sqrt(N)


def test_bad_options(topo):
    with pytest.raises(OptionError):
        run_ensemble(topo, 0)
    with pytest.raises(OptionError):
        run_ensemble(topo, 2, procedure="wobbly")
    with pytest.raises(
        OptionError, match="^workers must be at least 1, not 0$"
    ):  # a parameter, not --workers
        run_ensemble(topo, 2, workers=0)
    with pytest.raises(OptionError):
        run_ensemble(topo, 2, scheduler="tcp://127.0.0.1:9", connect_timeout=0.5)


def test_cli_ensemble_writes_report(tmp_path, capsys):
    from textile_dsl.cli import main

    rc = main(
        [
            "ensemble",
            "plain_weave",
            "-n",
            "4",
            "--seed",
            "1",
            "-o",
            str(tmp_path),
            "--workers",
            "1",
            "--quiet",
            "--save-specimens",
        ]
    )
    assert rc == 0

    def strict(token):
        raise AssertionError(f"non-standard JSON constant {token}")

    doc = json.loads((tmp_path / "report.json").read_text(), parse_constant=strict)
    rows = doc["procedures"]["markov"]["table"]
    assert {(r["genus"], r["variable"]) for r in rows} == {
        (g, v) for g in ("warp", "weft") for v in ("xi", "z", "area")
    }
    assert (tmp_path / "report.md").read_text().count("| warp |") >= 3
    assert (tmp_path / "curves_markov.png").stat().st_size > 10_000
    assert (tmp_path / "hist_markov.png").stat().st_size > 10_000
    assert len(list(tmp_path.glob("specimen_*.npz"))) == 4
    assert "warp" in capsys.readouterr().out
    assert main(["ensemble", "plain_weave", "-n", "0", "-o", str(tmp_path), "--quiet"]) == 2


def test_acceptance_and_size_study(serial, tmp_path):
    from textile_dsl.plots.canvas import save_figure
    from textile_dsl.plots.ensemble import narrowing_figure
    from textile_dsl.stats.report import acceptance
    from textile_dsl.stats.size_study import size_study

    arch = serial.topology.architecture
    col = serial.collate()
    loose = acceptance(col, arch, sigma_tol=10.0, zeta_tol=10.0, curve_tol=10.0)
    assert loose["passed"] and len(loose["rows"]) == 4 and len(loose["curves"]) == 4
    strict = acceptance(col, arch, sigma_tol=1e-6, zeta_tol=1e-6, curve_tol=1e-9)
    assert not strict["passed"] and not any(r["sigma_ok"] for r in strict["rows"])
    st = size_study(arch, [(1, 1), (2, 2)], n=4, seed=0, workers=1)
    assert st["W"] == [1.0, 4.0] and set(st["spread"]) == {"warp.xi", "warp.z", "weft.xi", "weft.z"}
    assert all(np.isfinite(s) for s in st["slope"].values())
    save_figure(narrowing_figure(st), tmp_path / "n.png", dpi=110)
    assert (tmp_path / "n.png").stat().st_size > 5_000


def test_generator_failure_names_the_specimen(topo, monkeypatch):
    import textile_dsl.generator as gen
    from textile_dsl.errors import GeneratorError

    def boom(*a, **k):
        raise GeneratorError("no room for the tows")

    monkeypatch.setattr(gen, "generate", boom)
    with pytest.raises(GeneratorError, match="specimen 0: no room"):
        run_ensemble(topo, 3, workers=1)


def test_cli_checks_workers_by_its_flag(tmp_path, capsys):
    from textile_dsl.cli import main

    for cmd in (["ensemble", "plain_weave", "-o", str(tmp_path / "r")], ["calibrate", "plain_weave"]):
        assert main([*cmd, "-n", "2", "--workers", "0", "--quiet"]) == 2
        assert "--workers must be at least 1, not 0" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_report_links_only_the_pictures_it_is_given(serial, tmp_path):
    from textile_dsl.stats.report import write_report

    arch = serial.topology.architecture
    runs = {"markov": {"result": serial, "collation": serial.collate(), "trial": None}}
    doc = write_report(tmp_path, arch, runs, figures={"markov": {"curves": "c.png"}})
    md = (tmp_path / "report.md").read_text()
    assert "![curves](c.png)" in md and "histograms" not in md
    assert doc["procedures"]["markov"]["figures"] == {"curves": "c.png"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json", "report.md"]  # stats draws nothing
