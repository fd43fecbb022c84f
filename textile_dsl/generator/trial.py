"""Step 1 of the pipeline: trial tow sections (systematic profiles + Markov-chain deviations).

Every tow is marched along the grid axis given by ``topology.tow_axis`` (0: sections at
constant x, i.e. on grid rows i; 1: sections at constant y).  The *section* on marching
row r is the tow's cut by that grid plane.  For a tow of nominal direction d and normal
n (the rho-axis) the nominal centreline satisfies ``p . n = tow_offset``; on the plane
``x = x_r`` (axis 0) it passes through ``y_nom = (rho - x_r n_x) / n_y``.  The along-tow
coordinate of the section is ``s = p . d`` and the genus' systematic profile of each
variable is evaluated at ``s - tow_phase`` (Eq. 3, first term).  Successive sections are
``step = dx / |d_x|`` apart along the tow (longer than dx for a bias tow).

Deviations (Eq. 3, second term) are Rouwenhorst Markov chains (:mod:`textile_dsl.generator.markov`)
calibrated to each genus' sigma and zeta with that step.  Procedure ``"smoothed"``
smooths them with the modified moving box (±1, four recursions, RMSD conserved);
``"cross-correlated"`` correlates the z deviations of crossing tows at their crossovers
(:func:`cross_correlate`).

Randomness: one ``SeedSequence`` from the caller's generator; tow m gets child m of
``SeedSequence.spawn``, so a tow's deviations do not depend on the order in which tows
are processed, and all five variables are always drawn (a zero sigma just scales to zero).

Periodic deviations (``periodic=True``, :func:`periodic_loops`)
----------------------------------------------------------------
In a specimen of whole unit cells the tow lattice of a genus is mapped onto itself by the
translations ``(Lx, 0)`` and ``(0, Ly)``.  A marching row r of the lattice tow k is one
section; the translation along the marching axis maps (k, r) to (k + A, r + N) (N rows,
``A = L_march n_march / spacing``), the one across it to (k + B, r) (``B = L_cross n_cross /
spacing > 0``); A and B are whole for whole cells.  The classes of sections under these
translations are the tows of the infinite periodic textile seen on the torus: with ``G =
gcd(A, B)``, ``A = G a``, ``B = G b``, there are G closed *loops*, loop ``c = k mod G``, each of
``R = N b`` sections, and section (k, r) sits at position ``phi = (r - N ((k - c)/G) a^-1) mod
R`` on its loop (``a^-1`` the inverse of a modulo b; 0 when b = 1).  Moving one row along a tow
moves one position along its loop, and translated sections share their position.  For a
tow along x or y (A = 0) the loop is the tow itself (R = N); a bias tow's loop runs through
several specimen tows.  Each loop of each genus gets its own stream (spawn key ``(2**31 - 2,
genus, c)`` below the specimen's) and one periodic sequence per variable
(:func:`textile_dsl.generator.markov.sample_periodic`: RMSD sigma, correlation
``exp(-d/zeta)`` with d the distance around the loop); tow k at row r takes the loop's value
at ``phi``.  So the trial tows
are one period of a periodic textile: a tow leaving a face continues, with the same section,
as the tow entering the opposite face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from textile_dsl._util import as_rng
from textile_dsl.errors import GeneratorError, OptionError
from textile_dsl.generator import markov
from textile_dsl.generator.grid import Grid
from textile_dsl.language.model import VARIABLES

__all__ = [
    "Sections",
    "Loops",
    "trial_sections",
    "tow_geometry",
    "periodic_loops",
    "cross_correlate",
    "MIN_AREA_FRACTION",
    "MIN_ASPECT",
]

#: areas are clipped below at this fraction of the genus' mean area (a deviation cannot make it <= 0)
MIN_AREA_FRACTION = 0.05
#: aspect ratios are clipped below at this value
MIN_ASPECT = 0.05


@dataclass
class Sections:
    """Trial sections of all tows, one entry per (tow, marching row), sorted by (tow, row).

    ``centre`` is the centroid position along the cross grid axis (mm; y for axis-0
    tows, x for axis-1 tows); ``nperp`` the obliquity factor |n . e_cross| (1 for a
    tow along a grid axis): a transverse distance u along n is ``u / nperp`` along the
    cross axis.  ``values`` holds the five variables (xi, z, area, aspect, angle)
    and ``deviation`` their stochastic parts, both (5, S).
    """

    tow: np.ndarray  # int32 (S,)
    row: np.ndarray  # int32 (S,)
    axis: np.ndarray  # int8 (S,)
    s: np.ndarray  # along-tow coordinate (mm) (S,)
    centre: np.ndarray  # cross-axis centroid (mm) (S,)
    nperp: np.ndarray  # (S,)
    values: np.ndarray  # (5, S)
    deviation: np.ndarray  # (5, S)

    @property
    def z(self) -> np.ndarray:
        return self.values[1]


def tow_geometry(topology, grid: Grid, m: int):
    """Marching rows, along-tow coordinates, nominal cross positions, obliquity and step of tow m."""
    ax = int(topology.tow_axis[m])
    d = np.asarray(topology.tow_direction[m], dtype=float)
    n = np.asarray(topology.tow_normal[m], dtype=float)
    rho = float(topology.tow_offset[m])
    rows = np.arange(grid.n(ax))
    march = (rows + 0.5) * grid.d(ax)
    cross_axis = 1 - ax
    nperp = abs(float(n[cross_axis]))
    dmarch = abs(float(d[ax]))
    if nperp < 1e-9 or dmarch < 1e-9:
        raise GeneratorError(f"tow {topology.tow_names[m]}: direction and marching axis are inconsistent")
    nominal = (rho - march * n[ax]) / n[cross_axis]
    s = march * d[ax] + nominal * d[cross_axis]
    step = grid.d(ax) / dmarch
    return ax, rows, s, nominal, nperp, step


@dataclass(frozen=True)
class Loops:
    """The periodic loops of a specimen's sections (module notes).

    ``loop[m]`` is the loop index c of tow m within its genus, ``position[m]`` the positions
    (int64, one per marching row) of its sections on that loop, ``length[m]`` the loop's
    number of sections R and ``step[m]`` the along-tow distance between successive sections
    (mm), so that the loop is ``length * step`` mm long.
    """

    loop: np.ndarray
    position: list
    length: np.ndarray
    step: np.ndarray

    def period(self, m: int) -> float:
        """Length (mm) of the loop of tow m."""
        return float(self.length[m] * self.step[m])


def _whole(value: float, what: str) -> int:
    k = int(round(value))
    if abs(value - k) > 1e-6 * max(1.0, abs(value)):
        raise OptionError(
            f"{what} {value:.9g} tow spacings, not a whole number: the tows do not repeat with the "
            "specimen, so periodic deviations need a specimen of whole unit cells"
        )
    return k


def periodic_loops(topology, grid: Grid) -> Loops:
    """Loop index and loop positions of every tow's sections (module notes, "Periodic deviations").

    Raises
    ------
    OptionError
        The specimen is not a whole number of unit cells, or a genus' tows do not repeat
        with the specimen's length and width.

    Notes
    -----
    O(N_t * rows).
    """
    cells = tuple(float(c) for c in topology.cells)
    if not all(abs(c - round(c)) <= 1e-9 * max(1.0, abs(c)) and round(c) >= 1 for c in cells):
        raise OptionError(
            f"periodic deviations need a specimen of whole unit cells, not {cells[0]:g} x {cells[1]:g} cells "
            "(give its size in unit cells rather than in mm)"
        )
    size = (float(topology.size[0]), float(topology.size[1]))
    nt = topology.n_tows
    loop = np.zeros(nt, np.int64)
    length = np.zeros(nt, np.int64)
    steps = np.zeros(nt)
    position = []
    for m in range(nt):
        g = topology.genus_of(m)
        ax, rows, _, _, _, step = tow_geometry(topology, grid, m)
        n = np.asarray(topology.tow_normal[m], dtype=float)
        cross = 1 - ax
        A = _whole(
            size[ax] * n[ax] / float(g.spacing),
            f"genus {g.name}: the specimen's {'xy'[ax]} length shifts its tows by",
        )
        B = _whole(
            size[cross] * n[cross] / float(g.spacing),
            f"genus {g.name}: the specimen's {'xy'[cross]} length shifts its tows by",
        )
        if B <= 0:
            raise GeneratorError(f"genus {g.name}: its tows do not cross the specimen's {'xy'[cross]} extent")
        G = math.gcd(abs(A), B)
        a, b = A // G, B // G
        N = len(rows)
        k = int(topology.tow_index[m])
        c = k % G
        tau = 0 if b == 1 else (-((k - c) // G) * pow(a, -1, b)) % b
        loop[m] = c
        length[m] = N * b
        steps[m] = step
        position.append((rows.astype(np.int64) + N * tau) % (N * b))
    return Loops(loop=loop, position=position, length=length, step=steps)


def _periodic_deviations(topology, loops: Loops, seed_seq, procedure: str) -> list:
    """Deviations (5, rows) of every tow from one periodic chain per (genus, loop, variable)."""
    cache: dict = {}
    out = []
    for m in range(topology.n_tows):
        gi = int(topology.genus[m])
        key = (gi, int(loops.loop[m]))
        if key not in cache:
            g = topology.genus_of(m)
            sig = np.array([g.sigma(v) for v in VARIABLES])
            zeta = np.array([g.zeta(v) for v in VARIABLES])
            rho = np.exp(-float(loops.step[m]) / zeta)
            rng = as_rng(
                np.random.SeedSequence(
                    entropy=seed_seq.entropy, spawn_key=tuple(seed_seq.spawn_key) + (2**31 - 2, gi, key[1])
                )
            )
            dev = markov.sample_periodic(rng, (len(VARIABLES),), int(loops.length[m]), rho, sig)
            if procedure == "smoothed":
                dev = markov.modified_moving_box(dev, half=1, recursions=4, axis=-1, periodic=True)
            cache[key] = dev
        out.append(cache[key][:, loops.position[m]])
    return out


@dataclass(frozen=True)
class _Plan:
    """What :func:`trial_sections` computes from the topology and the grid alone, for every seed.

    Per tow ``m`` (``tows[m]``): its genus, number of marching rows ``L``, the five sigmas and
    the chains' lag-one correlations ``exp(-step / zeta)``; and the concatenated (tow, row)
    arrays of the sections: tow, row, axis, along-tow coordinate, nominal cross position,
    obliquity, systematic values (5, S) and the lower bound of the area.
    """

    tows: tuple
    tow: np.ndarray
    row: np.ndarray
    axis: np.ndarray
    s: np.ndarray
    nominal: np.ndarray
    nperp: np.ndarray
    sysv: np.ndarray
    amin: np.ndarray


#: the plan of the last (topology, grid) seen: (weak reference to the topology, grid key, plan).
#: Ensembles generate many specimens of one topology; the systematic profiles, chain parameters
#: and section tables are the same for all of them (issue 13).
_LAST_PLAN: list = []


def _plan(topology, grid: Grid) -> _Plan:
    """The seed-independent part of :func:`trial_sections` (cached for the last topology and grid)."""
    key = (grid.nx, grid.ny, float(grid.lx), float(grid.ly))
    if _LAST_PLAN:
        ref, k, plan = _LAST_PLAN[0]
        if k == key and ref() is topology:
            return plan
    tows = []
    parts = []
    for m in range(topology.n_tows):
        g = topology.genus_of(m)
        ax, rows, s, nominal, nperp, step = tow_geometry(topology, grid, m)
        sig = np.array([g.sigma(v) for v in VARIABLES])
        zeta = np.array([g.zeta(v) for v in VARIABLES])
        rho = np.exp(-step / zeta)
        sl = s - float(topology.tow_phase[m])
        sysv = np.stack([g.profile(v)(sl) for v in VARIABLES])
        tows.append((g, len(rows), sig, rho))
        parts.append((m, ax, rows, s, nominal, nperp, sysv, g))
    plan = _Plan(
        tows=tuple(tows),
        tow=np.concatenate([np.full(len(p[2]), p[0], np.int32) for p in parts]),
        row=np.concatenate([p[2] for p in parts]).astype(np.int32),
        axis=np.concatenate([np.full(len(p[2]), p[1], np.int8) for p in parts]),
        s=np.concatenate([p[3] for p in parts]),
        nominal=np.concatenate([p[4] for p in parts]),
        nperp=np.concatenate([np.full(len(p[2]), p[5]) for p in parts]),
        sysv=np.concatenate([p[6] for p in parts], axis=1),
        amin=np.concatenate(
            [np.full(len(p[2]), MIN_AREA_FRACTION * p[7].profile("area").mean()) for p in parts]
        ),
    )
    for a in (plan.tow, plan.row, plan.axis, plan.s, plan.nominal, plan.nperp, plan.sysv, plan.amin):
        a.flags.writeable = False  # shared by the specimens: each gets copies where it may write
    try:
        import weakref

        _LAST_PLAN[:] = [(weakref.ref(topology), key, plan)]
    except TypeError:  # pragma: no cover - an object without weak references: no cache
        pass
    return plan


def trial_sections(
    topology,
    grid: Grid,
    seed_seq: np.random.SeedSequence,
    procedure: str = "markov",
    n_states: int = markov.DEFAULT_STATES,
    periodic: bool = False,
) -> tuple[Sections, dict]:
    """Generate the trial sections of every tow.

    With ``periodic`` the deviations wrap around the specimen (module notes, "Periodic
    deviations"); the specimen must be a whole number of unit cells.

    Returns
    -------
    Sections, dict
        The sections and counters (e.g. clipped areas, effective cross-correlations).

    Notes
    -----
    O(N_t * rows * n_states) time; one Python iteration per tow (not per grid point).  The
    seed-independent part (profiles, chain parameters, section tables) is computed once for
    the last topology and grid (:func:`_plan`), so an ensemble's specimens share it.
    """
    nt = topology.n_tows
    info: dict = {"clipped_area": 0, "clipped_aspect": 0}
    arch = topology.architecture
    plan = _plan(topology, grid)
    loops = periodic_loops(topology, grid) if periodic else None
    if loops is not None:
        devs = _periodic_deviations(topology, loops, seed_seq, procedure)
    else:
        children = seed_seq.spawn(nt)
        devs = []
        for m, (_, L, sig, rho) in enumerate(plan.tows):
            rng = as_rng(children[m])
            u = rng.random((len(VARIABLES), n_states - 1, L), dtype=np.float32)
            dev = markov.sample_rouwenhorst(u, rho, sig)
            if procedure == "smoothed":
                dev = markov.modified_moving_box(dev, half=1, recursions=4, axis=-1)
            devs.append(dev)
    dev = np.concatenate(devs, axis=1)
    nominal = plan.nominal.copy()
    sec = Sections(
        tow=plan.tow.copy(),
        row=plan.row.copy(),
        axis=plan.axis.copy(),
        s=plan.s.copy(),
        centre=nominal,
        nperp=plan.nperp.copy(),
        values=plan.sysv.copy(),
        deviation=dev,
    )
    if procedure == "cross-correlated" and arch.correlations:
        info.update(cross_correlate(topology, grid, sec, seed_seq, loops=loops))
    values = sec.values + sec.deviation
    # physical bounds: area and aspect stay positive
    amin = plan.amin
    info["clipped_area"] = int(np.count_nonzero(values[2] < amin))
    info["clipped_aspect"] = int(np.count_nonzero(values[3] < MIN_ASPECT))
    values[2] = np.maximum(values[2], amin)
    values[3] = np.maximum(values[3], MIN_ASPECT)
    sec.values = values
    sec.centre = nominal + values[0] / plan.nperp
    if loops is not None:
        _exact_translates(topology, sec, loops, nominal)
    return sec, info


def _exact_translates(topology, sec: Sections, loops: Loops, nominal: np.ndarray) -> None:
    """Make translated sections (one (genus, loop, position)) bitwise one section (in place).

    Their deviations are equal already; their systematic values agree only to the rounding of
    the file's cell sizes (1e-7 mm for the triaxial braid), so a section and its translate by
    the cross length would be two slightly different halves of one torus section.  Each takes
    the values of the first of its class, and the centre of that one shifted by the whole
    multiple of the cross length between their nominal centres.
    """
    pos = np.concatenate(loops.position)
    key = (
        np.asarray(topology.genus, np.int64)[sec.tow] * (int(loops.loop.max()) + 1) + loops.loop[sec.tow]
    ) * (int(loops.length.max()) + 1) + pos
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    rep = first[inv]
    moved = rep != np.arange(len(rep))
    if not moved.any():
        return
    s, r = np.flatnonzero(moved), rep[moved]
    L = np.where(sec.axis[s] == 0, float(topology.size[1]), float(topology.size[0]))
    sec.values[:, s] = sec.values[:, r]
    sec.deviation[:, s] = sec.deviation[:, r]
    sec.centre[s] = sec.centre[r] + np.round((nominal[s] - nominal[r]) / L) * L


def _loop_groups(loops: Loops, followers: list, genus_name: str) -> list:
    """Follower tows grouped by loop; each loop must be covered row by row by each of its tows."""
    groups: dict = {}
    for m in followers:
        if int(loops.length[m]) != len(loops.position[m]) or np.any(
            loops.position[m] != np.arange(len(loops.position[m]))
        ):
            raise GeneratorError(
                f"genus {genus_name}: the cross-correlated procedure with periodic deviations needs each "
                "follower loop to be one tow's length (its loop runs through several tows end to end)"
            )
        groups.setdefault(int(loops.loop[m]), []).append(m)
    return list(groups.values())


def _row_of_point(topology, grid: Grid, m: int, xy) -> int:
    ax = int(topology.tow_axis[m])
    r = int(np.floor(float(xy[ax]) / grid.d(ax)))
    return min(max(r, 0), grid.n(ax) - 1)


def cross_correlate(
    topology, grid: Grid, sec: Sections, seed_seq: np.random.SeedSequence, loops: Loops | None = None
) -> dict:
    """Correlate the deviations of follower tows with their leaders at crossovers (in place).

    For each ``correlation A/B v c`` rule, tow b of genus B that crosses tows a_1..a_K of
    genus A at along-tow rows r_1..r_K gets the deviation field

        Y = X + K (V - X[r])      with  K = Sigma_{s,r} Sigma_{r,r}^{-1},

    where X is its own Markov chain (covariance Sigma(d) = sigma^2 exp(-|d|/zeta)) and
    V is a Gaussian vector with covariance Sigma_{r,r} whose correlation with the
    leaders' deviations U_k at the crossovers is c:

        V = c (sigma_b / sigma_a) U + L eps,   L L^T = Sigma_{r,r} - c^2 sigma_b^2 I.

    Then Cov(Y) = Sigma exactly (the second-order statistics, i.e. sigma and the
    exponential autocorrelation with length zeta, are unchanged) and
    corr(Y[r_k], U_k) = c.  If Sigma_{r,r} - c^2 sigma_b^2 I is not positive
    semi-definite (crossovers closer than the correlation length allows for c), c is
    reduced to the largest feasible value for that tow and the reduction is reported.
    Leaders are processed before followers (genera in dependency order), so a genus
    may lead one rule and follow another; a cycle of rules is an error.

    With ``loops`` (periodic deviations) Sigma is the periodic exponential
    (:func:`textile_dsl.generator.markov.periodic_correlation`) around the follower's loop,
    so Y keeps that covariance and stays periodic.  The conditioning is done once per
    follower loop, on the crossovers of all the tows on it (translates of one another), and
    its result is given to all of them; a loop that runs through several tows end to end
    (longer than one tow) is refused.

    Notes
    -----
    O(K^3 + K * rows) per follower tow, K = its number of crossovers.
    """
    arch = topology.architecture
    names = list(topology.genus_names)
    info = {"correlated_tows": 0, "correlation_reduced": 0}
    rules = [r for r in arch.correlations if r.a in names and r.b in names]
    if not rules or len(topology.crossings) == 0:
        return info
    # dependency order of follower genera
    order: list = []
    pending = list(rules)
    while pending:
        ready = [r for r in pending if not any(q.b == r.a for q in pending)]
        if not ready:
            raise GeneratorError(
                "correlation rules form a cycle (" + ", ".join(f"{r.a}/{r.b}" for r in pending) + ")"
            )
        order.extend(ready)
        pending = [r for r in pending if r not in ready]
    vidx = {v: k for k, v in enumerate(VARIABLES)}
    # section offset of each tow (sections are sorted by (tow, row), rows start at 0)
    starts = np.searchsorted(sec.tow, np.arange(topology.n_tows))
    cross = np.asarray(topology.crossings).reshape(-1, 2)
    cxy = np.asarray(topology.crossing_xy).reshape(-1, 2)
    for ri, rule in enumerate(order):
        ga, gb = names.index(rule.a), names.index(rule.b)
        k = vidx[rule.variable]
        c = float(rule.coefficient)
        followers = np.flatnonzero(np.asarray(topology.genus) == gb).tolist()
        # periodic deviations: one conditioning per loop, shared by the tows on it (translates)
        groups = [[m] for m in followers] if loops is None else _loop_groups(loops, followers, rule.b)
        for group in groups:
            m = group[0]
            gen = np.asarray(topology.genus)
            sel = np.zeros(len(cross), bool)
            for q in group:
                sel |= ((gen[cross[:, 0]] == ga) & (cross[:, 1] == q)) | (
                    (gen[cross[:, 1]] == ga) & (cross[:, 0] == q)
                )
            if not sel.any():
                continue
            own = np.where(np.isin(cross[sel, 0], group), cross[sel, 0], cross[sel, 1])
            leaders = np.where(np.isin(cross[sel, 0], group), cross[sel, 1], cross[sel, 0])
            pts = cxy[sel]
            rows_b = np.array([_row_of_point(topology, grid, int(q), p) for q, p in zip(own, pts)])
            rows_a = np.array([_row_of_point(topology, grid, a, p) for a, p in zip(leaders, pts)])
            rows_b, uniq = np.unique(rows_b, return_index=True)
            leaders, rows_a = leaders[uniq], rows_a[uniq]
            gB = topology.genus_of(m)
            sb, zb = gB.sigma(rule.variable), gB.zeta(rule.variable)
            if sb <= 0:
                continue
            sa = np.array([topology.genus_of(a).sigma(rule.variable) for a in leaders])
            U = sec.deviation[k, starts[leaders] + rows_a]
            ok = sa > 0
            _, _, s_b, _, _, _ = tow_geometry(topology, grid, m)
            period = None if loops is None else loops.period(m)
            sc = s_b[rows_b]
            R = markov.periodic_correlation(sc[:, None] - sc[None, :], zb, period)
            lam = float(np.linalg.eigvalsh(R).min())
            ce = c
            if c * c > lam:
                ce = np.sign(c) * np.sqrt(max(lam, 0.0)) * 0.999
                info["correlation_reduced"] += 1
            # a dedicated stream per (rule, follower tow), independent of the tow streams and of order
            rng = as_rng(
                np.random.SeedSequence(
                    entropy=seed_seq.entropy, spawn_key=tuple(seed_seq.spawn_key) + (2**31 - 1, ri, int(m))
                )
            )
            S_rr = sb * sb * R
            C = S_rr - (ce * sb) ** 2 * np.eye(len(sc))
            w, Q = np.linalg.eigh(C)
            Lm = Q * np.sqrt(np.clip(w, 0, None))
            eps = rng.standard_normal(len(sc))
            lead = np.where(ok, ce * sb / np.where(ok, sa, 1.0) * U, 0.0)
            V = lead + Lm @ eps
            X = sec.deviation[k, starts[m] : starts[m] + np.count_nonzero(sec.tow == m)]
            S_sr = sb * sb * markov.periodic_correlation(s_b[:, None] - sc[None, :], zb, period)
            K = np.linalg.solve(S_rr, S_sr.T).T
            Y = X + K @ (V - X[rows_b])
            for q in group:  # the tows of one loop: same positions (module notes), same deviations
                sec.deviation[k, starts[q] : starts[q] + len(X)] = Y
            info["correlated_tows"] += len(group)
    return info
