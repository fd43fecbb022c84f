"""Ensembles of virtual specimens, generated in parallel, measured as µCT data are (Section 4.3).

:func:`run_ensemble` generates ``n`` specimens of one topology and measures
every section of every tow (:func:`~textile_dsl.stats.sections.section_statistics`),
for the corrected tows and, with ``keep_trial``, for the trial tows.  Only the
compact section statistics travel back from the workers (and, with
``save_dir``, each specimen is written there as ``specimen_NNN.npz``).

Executors: local worker processes (:class:`concurrent.futures.ProcessPoolExecutor`)
by default, the calling process for ``workers=1``, or a Dask distributed cluster
when ``scheduler`` is an address (``tcp://host:port``) or a
``distributed.Client``; Dask is driven through its ``concurrent.futures``
interface (``Client.get_executor``), so the code path is the same.  :func:`run_tasks` is the one
way the ensembles run (this one and the ensemble homogenization,
:mod:`textile_dsl.stats.homogenization`): executor, chunks, order of the results, clean-up.

Reproducibility: specimen ``k`` is generated with
``numpy.random.default_rng(SeedSequence(seed).spawn(n)[k])`` -- equivalently
``SeedSequence(seed, spawn_key=(k,))`` -- whatever the executor, the number of
workers or the chunking, and results are assembled in specimen order, so an
ensemble's statistics are bit-identical for 1, 2 or N workers and either executor.

Notes
-----
Embarrassingly parallel: time ~ n * (generation + O(records) statistics) / workers,
plus a fixed pool start-up (~0.3 s per worker process).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from textile_dsl.errors import GeneratorError, OptionError, TextileError
from textile_dsl.generator import PROCEDURES, check_procedure
from textile_dsl.stats.sections import SectionStats, nominal_sections, section_statistics

if TYPE_CHECKING:
    from textile_dsl.topology.topology import Topology

__all__ = [
    "EnsembleResult",
    "run_ensemble",
    "ensemble_counts",
    "run_tasks",
    "task_sizes",
    "specimen_seeds",
    "specimen_rng",
    "PROCEDURES",
]


def specimen_seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    """The ``n`` child seed sequences of an ensemble (``SeedSequence(seed).spawn(n)``)."""
    return np.random.SeedSequence(seed).spawn(n)


def specimen_rng(seed: int, k: int) -> np.random.Generator:
    """The generator of specimen ``k`` of an ensemble seeded with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))


@dataclass
class EnsembleResult:
    """Section statistics of an ensemble.

    Attributes
    ----------
    topology : Topology
    n : int
    seed : int
    procedure : str
    grid : tuple[int, int]
        (N_x, N_y) of the specimens.
    stats : SectionStats
        Corrected tows, all specimens (``specimen`` field = index k).
    trial_stats : SectionStats or None
        Trial (uncorrected) tows, with ``keep_trial``.
    info : list[dict]
        Per specimen: index, occupied points, generator counters.
    elapsed : float
        Wall time (s) of the generation and measurement.
    workers : int
    executor : str
    """

    topology: object
    n: int
    seed: int
    procedure: str
    grid: tuple
    stats: SectionStats
    trial_stats: SectionStats | None = None
    info: list = field(default_factory=list)
    elapsed: float = 0.0
    workers: int = 1
    executor: str = "serial"

    def collate(self, trial: bool = False, **kwargs):
        """Reference-period collation (:func:`textile_dsl.stats.collation.collate`) of the ensemble."""
        from textile_dsl.stats.collation import collate

        st = self.trial_stats if trial else self.stats
        if st is None:
            raise OptionError("the ensemble was run without keep_trial: no trial statistics")
        return collate(st, self.topology, **kwargs)


#: the nominal section table of the last (topology, grid) measured in this process: (weak
#: reference to the topology, table); the specimens of an ensemble share it, in a worker's tasks
#: and in the calling process alike
_LAST_NOMINAL: list = []


def _nominal_table(topology, spec):
    """:func:`~textile_dsl.stats.sections.nominal_sections` of ``spec``, kept for the next specimen."""
    import weakref

    if _LAST_NOMINAL:
        ref, nominal = _LAST_NOMINAL[0]
        if ref() is topology and nominal.matches(spec.x, spec.y, spec.spacing):
            return nominal
    nominal = nominal_sections(topology, spec.x, spec.y, spec.spacing)
    _LAST_NOMINAL[:] = [(weakref.ref(topology), nominal)]
    return nominal


def _one(topology, grid, spacing, procedure, k, ss, keep_trial, save_path, periodic=False):
    """Generate and measure specimen ``k``."""
    from textile_dsl.generator import generate

    try:
        spec = generate(
            topology,
            grid=grid,
            spacing=spacing,
            rng=ss,
            procedure=procedure,
            keep_trial=keep_trial,
            periodic=periodic,
        )
    except TextileError as exc:
        raise GeneratorError(f"specimen {k}: {exc}") from None
    nominal = _nominal_table(topology, spec)
    st = section_statistics(spec, specimen_index=k, nominal=nominal)
    tr = (
        section_statistics(spec, which="trial", specimen_index=k, nominal=nominal)
        if keep_trial and spec.trial is not None
        else None
    )
    if save_path is not None:
        from textile_dsl.formats.npz import save_specimen

        save_specimen(save_path, spec)
    info = {"index": k, "records": len(spec.occ), "grid": (len(spec.x), len(spec.y))}
    for key, val in (spec.stats.as_dict() if spec.stats is not None else {}).items():
        if isinstance(val, (int, float, np.integer, np.floating)):
            info[key] = float(val) if isinstance(val, (float, np.floating)) else int(val)
    return k, st, tr, info


def _chunk(topology, grid, spacing, procedure, keep_trial, periodic, items):
    """Worker task: generate and measure the specimens ``items = [(k, seedseq, save_path), ...]``.

    ``topology`` is a :class:`_PerProcess` in the calling process, the topology itself in a worker.
    """
    if isinstance(topology, _PerProcess):
        topology = topology.value
    return [_one(topology, grid, spacing, procedure, k, ss, keep_trial, p, periodic) for k, ss, p in items]


class _PerProcess:
    """A task argument that each worker process unpickles once per run, not once per task.

    Every task of a run carries the same pickled bytes and token; a worker keeps the object of
    the last token it saw, so the run's tasks share one topology object, and with it the
    per-topology tables (trial sections' plan, nominal sections) computed for its first
    specimen.  Only where the work happens changes, never a result.
    """

    __slots__ = ("value", "token", "_payload")

    def __init__(self, value):
        self.value = value
        self.token = os.urandom(8).hex()
        self._payload: bytes | None = None

    def __reduce__(self):
        if self._payload is None:
            self._payload = pickle.dumps(self.value, protocol=pickle.HIGHEST_PROTOCOL)
        return (_per_process_value, (self.token, self._payload))


#: the object of the last :class:`_PerProcess` token this process unpickled
_PER_PROCESS: dict = {}


def _per_process_value(token: str, payload: bytes):
    value = _PER_PROCESS.get(token)
    if value is None:
        value = pickle.loads(payload)
        _PER_PROCESS.clear()
        _PER_PROCESS[token] = value
    return value


#: glibc ``mallopt`` settings of a worker process (ours, measured on the unit-cell ensemble, issue 13):
#: arrays below 16 MB come from the heap, not from a fresh ``mmap``, and up to 64 MB of freed heap
#: stay mapped, so a specimen's temporaries reuse the previous specimen's pages instead of
#: faulting in new zero pages (about 2000 page faults, 4-5 ms of system time, per unit cell)
_M_MMAP_THRESHOLD = (-3, 16 << 20)
_M_TRIM_THRESHOLD = (-1, 64 << 20)


def _worker_init() -> None:
    """Initializer of a local worker process: keep freed memory for reuse (glibc only).

    What the commands' ``tune_allocator`` does for the command's own process, here for the
    worker processes :func:`run_tasks` starts (never for the caller's process).  Only the
    allocator's reuse of memory changes, never a result; where the C library has no
    ``mallopt`` (not glibc) this does nothing.
    """
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # pragma: no cover - not glibc
        return
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    for param, value in (_M_MMAP_THRESHOLD, _M_TRIM_THRESHOLD):
        mallopt(param, value)


def _executor(workers, scheduler, timeout=10.0):
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - optional dependency
            raise OptionError("a scheduler needs the 'dask' extra: pip install 'textile-dsl[dask]'") from None
        if isinstance(scheduler, Client):
            return (
                scheduler.get_executor(pure=False),
                None,
                "dask",
                max(1, len(scheduler.scheduler_info().get("workers", {})) or 1),
            )
        try:
            client = Client(str(scheduler), timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise OptionError(f"cannot connect to the Dask scheduler at {scheduler!r}: {exc}") from None
        nworkers = max(1, len(client.scheduler_info().get("workers", {})))
        return client.get_executor(pure=False), client, "dask", nworkers
    if workers == 1:
        return None, None, "serial", 1
    return cf.ProcessPoolExecutor(max_workers=workers, initializer=_worker_init), None, "processes", workers


def ensemble_counts(n: int, workers: int | None) -> tuple[int, int]:
    """The ensemble size (at least 1) and the local worker count (default all cores, at least 1).

    Raises
    ------
    OptionError
        A size or a worker count below 1.
    """
    if int(n) < 1:
        raise OptionError(f"the ensemble size must be at least 1, not {n}")
    if workers is None:
        workers = os.cpu_count() or 1
    if int(workers) < 1:
        raise OptionError(f"workers must be at least 1, not {workers}")
    return int(n), int(workers)


def task_sizes(n: int, workers: int, chunk: int | None = None) -> list[int]:
    """How many of ``n`` items each task of :func:`run_tasks` gets, in submission order.

    ``chunk`` items a task if given; otherwise guided self-scheduling: each task takes
    ``ceil(left / (2 workers))`` of the items left (at least 2, our choice), so the first tasks
    are large (few round trips) and the last ones small, and the workers finish within about
    one small task of each other however their speeds differ (a shared machine).

    Examples
    --------
    >>> task_sizes(200, 2)
    [50, 38, 28, 21, 16, 12, 9, 7, 5, 4, 3, 2, 2, 2, 1]
    >>> task_sizes(10, 2, chunk=4)
    [4, 4, 2]
    """
    sizes: list[int] = []
    left = int(n)
    while left > 0:
        size = int(chunk) if chunk else max(2, -(-left // (2 * max(1, int(workers)))))
        sizes.append(min(size, left))
        left -= sizes[-1]
    return sizes


def run_tasks(
    task: Callable[[list], list],
    items: list,
    *,
    workers: int = 1,
    scheduler: Any = None,
    connect_timeout: float = 10.0,
    chunk: int | None = None,
    callback: Callable[[int, int], None] | None = None,
) -> tuple[list, str, int]:
    """Run ``task`` over ``items`` in the calling process, on local processes or on Dask.

    ``task(some_items)`` returns one result per item, a tuple whose first entry is the item's
    index in ``items``; it must be picklable (a module-level function or a ``functools.partial``
    of one) for an executor.  In the calling process (``workers=1``, no scheduler) every item is
    its own task; else ``chunk`` items a task (default: :func:`task_sizes`, large tasks first and
    small ones last).  An error or
    an interrupt cancels the tasks not yet started; the pool is shut down and a client made
    from an address is closed in every case.

    Returns
    -------
    results : list
        The results in item order (whatever the order the tasks finished in).
    kind : {"serial", "processes", "dask"}
    n_workers : int

    Notes
    -----
    ``callback(done, total)`` is called in the calling process as items complete.
    """
    n = len(items)
    ex, client, kind, nw = _executor(workers, scheduler, connect_timeout)
    results: list = [None] * n
    futs: list = []
    done = 0
    ok = False
    try:
        if ex is None:
            for it in items:
                for r in task([it]):
                    results[r[0]] = r
                done += 1
                if callback:
                    callback(done, n)
        else:
            bounds = np.cumsum([0, *task_sizes(n, nw, chunk)])
            futs = [ex.submit(task, items[a:b]) for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist())]
            for fut in cf.as_completed(futs):
                for r in fut.result():
                    results[r[0]] = r
                    done += 1
                if callback:
                    callback(done, n)
        ok = True
    finally:
        if ex is not None:
            if not ok:  # an error or ^C: do not wait for the queued tasks
                for f in futs:
                    f.cancel()
            ex.shutdown(wait=True)
        if client is not None:
            client.close()
    return results, kind, nw


def run_ensemble(
    topology: Topology,
    n: int,
    *,
    seed: int = 0,
    grid: tuple[int, int] | None = None,
    spacing: float | None = None,
    procedure: str = "markov",
    workers: int | None = None,
    scheduler: str | Any | None = None,
    keep_trial: bool = True,
    save_dir: str | os.PathLike[str] | None = None,
    callback: Callable[[int, int], None] | None = None,
    chunk: int | None = None,
    connect_timeout: float = 10.0,
    periodic: bool = False,
) -> EnsembleResult:
    """Generate and measure ``n`` specimens of ``topology``.

    Parameters
    ----------
    topology : Topology
        From ``Architecture.compile(cells=...)``.
    n : int
        Ensemble size.
    seed : int
        Root seed; specimen ``k`` uses ``SeedSequence(seed).spawn(n)[k]``.
    grid : (int, int), optional
        Grid points (N_x, N_y); default the generator's (0.1 mm spacing).
    spacing : float, optional
    procedure : {"markov", "smoothed", "cross-correlated"}
    workers : int, optional
        Local worker processes (default ``os.cpu_count()``); 1 runs in-process.
    scheduler : str or distributed.Client, optional
        Dask scheduler address or client; overrides ``workers``.
    keep_trial : bool
        Also measure the trial (uncorrected) tows.
    save_dir : path, optional
        Write every specimen as ``save_dir/specimen_NNN.npz``.
    callback : callable(done, total), optional
        Called in the calling process as specimens complete.
    chunk : int, optional
        Specimens per task (default: :func:`task_sizes`, large tasks first and small ones last).
    connect_timeout : float
        Seconds to wait for a Dask scheduler given by address.
    periodic : bool
        Periodic-deviation specimens (:func:`textile_dsl.generator.generate`).

    Returns
    -------
    EnsembleResult

    Notes
    -----
    The result does not depend on ``workers``, ``scheduler`` or ``chunk``.
    """
    n, workers = ensemble_counts(n, workers)
    check_procedure(procedure)  # here, before any worker starts
    seeds = specimen_seeds(seed, n)
    width = max(3, len(str(n - 1)))
    paths: list[str | None] = [None] * n
    if save_dir is not None:
        save_dir = Path(save_dir)
        save_dir.mkdir(parents=True, exist_ok=True)
        paths = [str(save_dir / f"specimen_{k:0{width}d}.npz") for k in range(n)]
    items = [(k, seeds[k], paths[k]) for k in range(n)]
    t0 = time.perf_counter()
    results, kind, nw = run_tasks(
        partial(_chunk, _PerProcess(topology), grid, spacing, procedure, keep_trial, periodic),
        items,
        workers=workers,
        scheduler=scheduler,
        connect_timeout=connect_timeout,
        chunk=chunk,
        callback=callback,
    )
    elapsed = time.perf_counter() - t0
    stats = SectionStats.concat([r[1] for r in results], renumber=False)
    trial = None
    trials = [r[2] for r in results if r[2] is not None]
    if keep_trial and len(trials) == len(results):
        trial = SectionStats.concat(trials, renumber=False)
    g = results[0][3]["grid"]
    return EnsembleResult(
        topology=topology,
        n=n,
        seed=int(seed),
        procedure=procedure,
        grid=tuple(g),
        stats=stats,
        trial_stats=trial,
        info=[r[3] for r in results],
        elapsed=elapsed,
        workers=nw,
        executor=kind,
    )
