"""A generated virtual specimen: tows discretised on a common x-y grid (Eq. 5).

Storage is sparse: one record per occupied (tow, grid point) with the tow's
z-interval [z<, z>] there.  Never a dense tows x Nx x Ny array.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from textile_dsl.topology.topology import Topology

__all__ = ["Occupancy", "Specimen", "GenerationReport", "CONTACT_ABUTMENT", "CONTACT_Z"]

#: ``contacts[:, 4]`` kinds
CONTACT_ABUTMENT = 0  # edge-retreat abutment between same-genus tows (Sec. 3.3(b))
CONTACT_Z = 1  # z-contact: contiguous intervals after z-ordering (Sec. 3.4(b))


@dataclass
class Occupancy:
    """One row per occupied (tow, grid point); sorted by (tow, i, j).

    ``i`` indexes ``x`` and ``j`` indexes ``y``.  ``zlo <= zhi`` (mm).
    """

    tow: np.ndarray  # int32
    i: np.ndarray  # int32
    j: np.ndarray  # int32
    zlo: np.ndarray  # float64
    zhi: np.ndarray  # float64

    def __len__(self) -> int:
        return int(len(self.tow))

    def sorted(self) -> Occupancy:
        """A copy sorted by (tow, i, j)."""
        order = np.lexsort((self.j, self.i, self.tow))
        return Occupancy(self.tow[order], self.i[order], self.j[order], self.zlo[order], self.zhi[order])

    def arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """The ``occ_*`` arrays of ``specimen.npz`` (``prefix`` ``"trial_"`` for the trial tows)."""
        return {  # the columns themselves where they have the file's dtype already (no copy)
            f"{prefix}occ_tow": np.asarray(self.tow, dtype=np.int32),
            f"{prefix}occ_i": np.asarray(self.i, dtype=np.int32),
            f"{prefix}occ_j": np.asarray(self.j, dtype=np.int32),
            f"{prefix}occ_zlo": np.asarray(self.zlo, dtype=np.float64),
            f"{prefix}occ_zhi": np.asarray(self.zhi, dtype=np.float64),
        }


@dataclass(frozen=True)
class GenerationReport:
    """What one run of the generator did: sizes, counters per step and timings.

    Built by :func:`textile_dsl.generator.generate` as ``Specimen.stats``; the fields are
    described in ``docs/method.md`` (section ``Specimen.stats``).

    Attributes
    ----------
    tows : int
        Tows in the topology.
    grid : (int, int)
        Grid points (Nx, Ny).
    procedure : str
        "markov", "smoothed" or "cross-correlated".
    correlation_rules : int
        ``correlation`` statements of the architecture.
    clipped_area, clipped_aspect : int
        Trial sections whose area or aspect ratio was clipped to the physical minimum.
    correlated_tows, correlation_reduced : int
        Cross-correlated procedure: tows correlated at crossovers, and those whose coefficient
        was reduced to the largest feasible value (0 for the other procedures).
    trial_records : int
        Records of the discretised trial tows.
    edge_retreat_rows, edge_retreat_passes, edge_retreat_area_unrestored : int
    edge_retreat_conflicts, edge_retreat_unconverged : int
        Step 3 (rho-ordering by edge retreat and dilation).
    cycle_points, cycle_records_removed, cycle_unresolved : int
        Step 4a (O^(z) cycles among cohabiting tows).
    zorder_points, zorder_records_moved, zorder_rounds, zorder_unresolved : int
        Step 4 (z-ordering; ``zorder_points`` are the points with errors).
    zorder_sections_shifted : int
        Step 4: sections translated rigidly by the z-ordering (:mod:`.section_shift`).
    smoothing_points_restored, smoothing_points_recorrected, smoothing_records_changed : int
        Step 5 (constrained smoothing).
    order_errors : int
        Record pairs left out of O^(z) order, zero-length records included (step 6).
    records, occupied_points, contacts, abutments : int
        The corrected specimen: records, occupied grid points, contacts, abutments among them.
    times : dict of str to float
        Seconds per stage (the keys of :data:`textile_dsl.generator.STAGES`).
    time_s : float
        Seconds in total.

    Examples
    --------
    >>> r = GenerationReport(tows=2, grid=(3, 3), procedure="markov", edge_retreat_rows=4, zorder_points=1)
    >>> r.corrections
    5
    >>> list(r.as_dict())[:4]
    ['tows', 'grid', 'procedure', 'correlation_rules']
    """

    tows: int
    grid: tuple[int, int]
    procedure: str
    correlation_rules: int = 0
    clipped_area: int = 0
    clipped_aspect: int = 0
    correlated_tows: int = 0
    correlation_reduced: int = 0
    trial_records: int = 0
    edge_retreat_rows: int = 0
    edge_retreat_passes: int = 0
    edge_retreat_area_unrestored: int = 0
    edge_retreat_conflicts: int = 0
    edge_retreat_unconverged: int = 0
    cycle_points: int = 0
    cycle_records_removed: int = 0
    cycle_unresolved: int = 0
    zorder_points: int = 0
    zorder_records_moved: int = 0
    zorder_rounds: int = 0
    zorder_unresolved: int = 0
    zorder_sections_shifted: int = 0
    smoothing_points_restored: int = 0
    smoothing_points_recorrected: int = 0
    smoothing_records_changed: int = 0
    order_errors: int = 0
    records: int = 0
    occupied_points: int = 0
    contacts: int = 0
    abutments: int = 0
    times: dict[str, float] = field(default_factory=dict)
    time_s: float = 0.0

    @property
    def corrections(self) -> int:
        """Corrections made: edge-retreat rows + z-ordering points + cycle records removed."""
        return self.edge_retreat_rows + self.zorder_points + self.cycle_records_removed

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict in field order, ``corrections`` after ``abutments``.

        Notes
        -----
        O(fields); ``times`` is copied.
        """
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = dict(value) if isinstance(value, dict) else value
            if f.name == "abutments":
                out["corrections"] = self.corrections
        return out


@dataclass
class Specimen:
    """A corrected virtual specimen.

    Attributes
    ----------
    topology : Topology
    x, y : ndarray of float64
        Grid coordinates (mm), shapes (N_x,) and (N_y,).
    occ : Occupancy
        The corrected tows.
    trial : Occupancy or None
        The uncorrected trial tows (kept on request).
    contacts : ndarray of int32, (K, 5)
        Rows (tow_a, tow_b, i, j, kind), kind CONTACT_ABUTMENT or CONTACT_Z.
    seed : int or None
    procedure : str
        "markov", "smoothed" or "cross-correlated".
    stats : GenerationReport or None
        What the generator did (counters per step, timings); None for a specimen read from a file
        or built by hand.
    periodic : bool
        A periodic-deviation specimen (``generate(..., periodic=True)``): its deviations wrap
        around the specimen, which is one period of a periodic textile.
    """

    topology: Topology
    x: np.ndarray
    y: np.ndarray
    occ: Occupancy
    trial: Occupancy | None = None
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, 5), np.int32))
    seed: int | None = None
    procedure: str = "markov"
    stats: GenerationReport | None = None
    periodic: bool = False

    @property
    def spacing(self) -> tuple[float, float]:
        """Grid spacing (dx, dy) in mm (1.0 along an axis of a single grid line)."""
        dx = float(self.x[1] - self.x[0]) if len(self.x) > 1 else 1.0
        dy = float(self.y[1] - self.y[0]) if len(self.y) > 1 else 1.0
        return dx, dy
