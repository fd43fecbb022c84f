"""The generator pipeline (the paper's Fig. 10 sequence), driven only by the compiled topology.

Steps, in this order (each a function of its own module):

1. ``trial``        trial tows: systematic profiles + Markov-chain deviations
                    (optionally smoothed, or cross-correlated at crossovers);
2. ``discretize``   elliptical sections -> z-intervals at grid points (Appendix A, area-conserving);
3. ``edge_retreat`` rho-ordering of same-genus tows + linear z-dilation restoring section areas;
4. ``zorder``       z-ordering at multiply occupied points, contiguous re-stacking
                    (lengths kept), after ``cycles`` has removed the rare O^(z) cycles among
                    cohabiting tows (thinnest edge sliver gives way); sections are translated
                    rigidly and each block anchored on its thinnest member (``section_shift``);
5. ``smoothing``    modified moving-box smoothing of the z surfaces along the fibre direction,
                    constrained so that no interpenetration or ordering error can be re-created
                    and every contact of the z-ordering is kept;
6. ``verify``       final check: no interpenetration; O^(z) obeyed by every record (zero-length
                    ones included); contacts tagged.

No step looks at architecture or genus names: everything comes from O^(z), O^(rho),
the tow list and the genera's profiles and statistics.

With ``periodic=True`` (periodic-deviation specimens) steps 2-5 work on the torus
(:mod:`.torus`): each torus section is discretised once, whole, its records wrapped into the box,
and edge retreat and smoothing take their neighbourhoods modulo the grid, so the specimen is one
period of a periodic textile (tiled, it has no seam).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from textile_dsl._util import RngLike, as_rng
from textile_dsl.errors import GeneratorError, OptionError
from textile_dsl.generator.cycles import break_cycles
from textile_dsl.generator.discretize import discretize
from textile_dsl.generator.edge_retreat import edge_retreat
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.section_shift import zorder_sections
from textile_dsl.generator.smoothing import CONTACT_TOL, smooth_surfaces
from textile_dsl.generator.specimen import (
    CONTACT_ABUTMENT,
    CONTACT_Z,
    GenerationReport,
    Occupancy,
    Specimen,
)
from textile_dsl.generator.torus import TorusWrap, abutment_tows, discretize_torus
from textile_dsl.generator.trial import periodic_loops, trial_sections
from textile_dsl.generator.verify import check_occupancy
from textile_dsl.generator.zorder import size_classes
from textile_dsl.geometry import Z_TOL
from textile_dsl.topology.topology import Topology

__all__ = ["generate", "check_procedure", "PROCEDURES", "STAGES"]

#: how the trial deviations are made (Section 4.3 cases (i)-(iii)); the one list of them
PROCEDURES = ("markov", "smoothed", "cross-correlated")
#: progress stages reported to ``callback(stage, fraction)``
STAGES = ("trial", "discretize", "edge_retreat", "zorder", "smoothing", "verify")


def check_procedure(procedure: str) -> str:
    """``procedure`` if it is one of :data:`PROCEDURES`, else :class:`~textile_dsl.errors.OptionError`.

    Examples
    --------
    >>> check_procedure("smoothed")
    'smoothed'
    """
    if procedure not in PROCEDURES:
        raise OptionError(f"unknown procedure {procedure!r}; use one of {', '.join(PROCEDURES)}")
    return procedure


def _seed_of(rng: RngLike) -> tuple[np.random.SeedSequence, int | None]:
    """The root SeedSequence of a specimen, and its seed (an int, else None), from ``rng``.

    ``rng`` is normalised by :func:`textile_dsl._util.as_rng`; the tows' streams are then spawned
    from the resulting generator's seed sequence (:mod:`.trial`), so an int seed, or a
    SeedSequence, gives the same specimen as ``SeedSequence(seed)`` spawned directly.  A caller's
    Generator gives one child sequence drawn from it (reproducible for a seeded generator).
    """
    if isinstance(rng, (bool, np.bool_)) or not (
        rng is None or isinstance(rng, (int, np.integer, np.random.Generator, np.random.SeedSequence))
    ):
        raise OptionError(f"seed must be a non-negative integer, a numpy Generator or None, not {rng!r}")
    seed: int | None = None
    if isinstance(rng, (int, np.integer)):
        if int(rng) < 0:
            raise OptionError(f"seed must be a non-negative integer, a numpy Generator or None, not {rng!r}")
        rng = seed = int(rng)
    elif isinstance(rng, np.random.SeedSequence):
        if isinstance(rng.entropy, int) and not rng.spawn_key:
            seed = int(rng.entropy)
        # a fresh copy: spawning children from the caller's object would change it between calls
        rng = np.random.SeedSequence(entropy=rng.entropy, spawn_key=rng.spawn_key, pool_size=rng.pool_size)
    gen = as_rng(rng)
    if gen is rng:  # the caller's own generator
        return np.random.SeedSequence(int(gen.integers(0, 2**63))), None
    ss = gen.bit_generator.seed_seq
    assert isinstance(ss, np.random.SeedSequence)  # as_rng seeds PCG64 from a SeedSequence
    return ss, seed


def _contacts(tow, i, j, zlo, zhi, groups):
    """Z-contacts: intervals of positive length at a point, consecutive in z among those, touching.

    Touching is within :data:`~.smoothing.CONTACT_TOL`; a zero-length record between two
    touching tows (an abutment marker on their contact) does not hide their contact.

    Notes
    -----
    Per class of points with k records: the records are gathered once as (P, k) arrays and
    sorted along each row (stably, by ``zlo + 1e-6 zhi``, zero-length records last), so no
    full-length key or thickness array is built and the pairs read the sorted rows.
    """
    order, starts, sizes = groups
    out = []
    for k, I in size_classes(order, starts, sizes):
        lo, hi = zlo[I], zhi[I]
        mat = (hi - lo) > Z_TOL
        zk = 1e-6 * hi
        zk += lo
        zk[~mat] = np.inf  # zero-length records sort last
        if k == 2:  # a stable sort of two: swap where the second is strictly lower
            srt = np.broadcast_to(np.arange(2), (len(I), 2)).copy()
            srt[zk[:, 1] < zk[:, 0]] = (1, 0)
        else:
            srt = np.argsort(zk, axis=1, kind="stable")
        del zk
        del mat
        srt += np.arange(0, srt.size, k)[:, None]  # flat positions: one gather per array
        I = I.ravel().take(srt)  # one array at a time: each unsorted one is freed at once
        lo = lo.ravel().take(srt)
        hi = hi.ravel().take(srt)
        del srt
        mat = (hi - lo) > Z_TOL
        T = tow[I]
        touch = mat[:, :-1] & mat[:, 1:]
        touch &= np.abs(lo[:, 1:] - hi[:, :-1]) <= CONTACT_TOL
        touch &= T[:, :-1] != T[:, 1:]
        rows, cols = np.nonzero(touch)  # row-major: the pairs in point order, bottom to top
        a = I[rows, cols]
        c = np.empty((len(a), 5), np.int32)
        c[:, 0] = T[rows, cols]
        c[:, 1] = T[rows, cols + 1]
        c[:, 2] = i[a]
        c[:, 3] = j[a]
        c[:, 4] = CONTACT_Z
        out.append(c)
    if not out:
        return np.zeros((0, 5), np.int32)
    return np.concatenate(out)


def _sorted_occupancy(rec, g) -> Occupancy:
    """Copy of the records as an Occupancy sorted by (tow, i, j) (one int64 key, one argsort)."""
    key = (rec.tow.astype(np.int64) * g.nx + rec.i) * g.ny + rec.j
    o = np.argsort(key, kind="stable")
    return Occupancy(rec.tow[o], rec.i[o], rec.j[o], rec.zlo[o], rec.zhi[o])


def generate(
    topology: Topology,
    *,
    grid: tuple[int, int] | None = None,
    spacing: float | None = None,
    rng: RngLike = None,
    procedure: str = "markov",
    keep_trial: bool = False,
    callback: Callable[[str, float], object] | None = None,
    periodic: bool = False,
) -> Specimen:
    """Generate one corrected virtual specimen.

    Parameters
    ----------
    topology : Topology
        Compiled topology (tows, O^(z), O^(rho), crossings) of the specimen.
    grid : (int, int), optional
        Grid points (Nx, Ny) over ``[0, Lx] x [0, Ly]``.  Exclusive with ``spacing``.
    spacing : float, optional
        Grid spacing in mm (default 0.1).  Grid points are cell centres,
        ``x_i = (i + 0.5) Lx / Nx``.
    rng : int, numpy.random.Generator, SeedSequence or None
        Seed, normalised by :func:`textile_dsl._util.as_rng`.  The same int gives the same
        specimen (and the same ``specimen.npz`` bytes).
    procedure : {"markov", "smoothed", "cross-correlated"}
        How the trial deviations are made (Section 4.3 cases (i)-(iii)).
    keep_trial : bool
        Keep the uncorrected discretised trial tows in ``Specimen.trial``.
    callback : callable(stage: str, fraction: float), optional
        Progress report after each stage (see ``STAGES``).
    periodic : bool
        Periodic-deviation specimen: the stochastic deviations of every tow wrap around the
        specimen's length and width (same sigma and ``exp(-d/zeta)`` correlation, d the
        distance around the loop; Gaussian, :mod:`textile_dsl.generator.markov`), so the trial tows are one period
        of a periodic textile and periodic boundary conditions fit it.  Needs whole unit
        cells.  Default False: open Markov chains, the paper's method, bytes unchanged.

    Returns
    -------
    Specimen
        With ``stats``, the :class:`~textile_dsl.generator.specimen.GenerationReport` of the run.

    Notes
    -----
    Time and memory O(occupied grid points) plus O(tows * rows) for the trial chains;
    no loop over grid points in Python.
    """
    check_procedure(procedure)
    if not isinstance(periodic, (bool, np.bool_)):
        raise OptionError(f"periodic must be true or false, not {periodic!r}")
    t0 = time.perf_counter()
    times: dict[str, float] = {}
    g = make_grid(topology.size, grid=grid, spacing=spacing)
    ss, seed = _seed_of(rng)
    nt = topology.n_tows
    genus = np.asarray(topology.genus, dtype=np.int64)
    # dense int8 arrays, or the compiler's lazy OrderingRules (same [m, n] array lookups)
    Oz = topology.Oz.astype(np.int8, copy=False) if isinstance(topology.Oz, np.ndarray) else topology.Oz
    Orho = (
        topology.Orho.astype(np.int8, copy=False) if isinstance(topology.Orho, np.ndarray) else topology.Orho
    )
    counters: dict[str, int] = {}  # the steps' counters, fields of the GenerationReport

    def report(stage, t):
        times[stage] = time.perf_counter() - t
        if callback is not None:
            callback(stage, (STAGES.index(stage) + 1) / len(STAGES))

    if nt == 0:
        raise GeneratorError("the topology has no tows inside the specimen")
    # 1. trial tows
    t = time.perf_counter()
    sec, info = trial_sections(topology, g, ss, procedure=procedure, periodic=bool(periodic))
    counters.update(info)
    report("trial", t)
    # 2. discretisation
    t = time.perf_counter()
    torus = None
    if periodic:  # the sections on the torus: whole, wrapped; the corrections wrap around the faces
        rec, torus = discretize_torus(sec, g, topology, periodic_loops(topology, g))
    else:
        rec = discretize(sec, g, nt)
    trial = _sorted_occupancy(rec, g) if keep_trial else None
    counters["trial_records"] = len(rec.tow)
    report("discretize", t)
    # 3. rho-ordering: edge retreat + dilation
    t = time.perf_counter()
    wrap = None if torus is None else TorusWrap(torus, genus)
    rec, abut, info = edge_retreat(rec, genus, Orho, wrap=wrap)
    if torus is not None:  # a torus section's records belong to several specimen tows
        abut = abutment_tows(rec, torus, abut)
    counters.update(info)
    report("edge_retreat", t)
    # 4. z-ordering (after breaking O^(z) cycles among cohabiting tows, if any)
    t = time.perf_counter()
    rec, info = break_cycles(rec, Oz, g.ny)
    key, groups = info.pop("groups")  # one grouping by grid point for steps 4-6 (the records stay)
    del key  # the grouping is all that steps 4-6 read
    counters.update(info)
    counters.update(zorder_sections(rec, Oz, genus, groups))
    report("zorder", t)
    # 5. smoothing of the z surfaces along the fibres (constrained)
    t = time.perf_counter()
    sys_z = (sec.values[1] - sec.deviation[1])[rec.rec_sec]
    info = smooth_surfaces(rec, sys_z, None, topology, g, groups=groups, torus=torus)
    counters.update(info)
    report("smoothing", t)
    # 6. verification and contacts
    t = time.perf_counter()
    chk = check_occupancy(
        rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, Oz, genus, g.ny, groups=groups, pairs=False
    )
    if chk.overlaps:
        raise GeneratorError(
            f"internal error: {chk.overlaps} interpenetrating record pairs remain after the corrections"
        )
    counters["order_errors"] = chk.order_errors
    cz = _contacts(rec.tow, rec.i, rec.j, rec.zlo, rec.zhi, groups)
    npts = len(groups[1])
    # the working set of steps 4-6 is no longer needed: free it before the sorted copy
    del chk, groups, sys_z
    npg = g.nx * g.ny
    okey = rec.tow.astype(np.int64) * npg + rec.i.astype(np.int64) * g.ny + rec.j
    srt = np.argsort(okey, kind="stable")  # keys are unique: one record per (tow, grid point)
    okey = okey[srt]
    cols = [rec.tow, rec.i, rec.j, rec.zlo, rec.zhi]
    del rec
    for c in range(len(cols)):  # gather one column at a time, dropping the unsorted one
        cols[c] = cols[c][srt]
    del srt
    occ = Occupancy(*cols)
    del cols
    # abutments still present (both tows keep the point)
    if len(abut):
        akey = abut[:, 2].astype(np.int64) * g.ny + abut[:, 3]

        def present(k):
            pos = np.minimum(np.searchsorted(okey, k), len(okey) - 1)
            return okey[pos] == k

        valid = present(abut[:, 0].astype(np.int64) * npg + akey) & present(
            abut[:, 1].astype(np.int64) * npg + akey
        )
        ab = np.unique(abut[valid], axis=0)
        ab = np.column_stack([ab, np.full(len(ab), CONTACT_ABUTMENT)]).astype(np.int32)
    else:
        ab = np.zeros((0, 5), np.int32)
    contacts = np.concatenate([ab, cz]) if len(cz) else ab
    if len(contacts):
        ck = contacts.astype(np.int64)
        contacts = contacts[
            np.argsort(
                ((ck[:, 0] * topology.n_tows + ck[:, 1]) * npg + ck[:, 2] * g.ny + ck[:, 3]) * 2 + ck[:, 4]
            )
        ]
    report("verify", t)
    stats = GenerationReport(
        tows=nt,
        grid=(g.nx, g.ny),
        procedure=procedure,
        correlation_rules=len(topology.architecture.correlations),
        **counters,
        records=len(occ),
        occupied_points=int(npts),
        contacts=int(len(contacts)),
        abutments=int(len(ab)),
        times=times,
        time_s=time.perf_counter() - t0,
    )
    return Specimen(
        topology=topology,
        x=g.x,
        y=g.y,
        occ=occ,
        trial=trial,
        contacts=contacts,
        seed=seed,
        procedure=procedure,
        stats=stats,
        periodic=bool(periodic),
    )
