"""Centroid, area and principal second moments of tow sections made of grid rectangles.

The one home of the section-moment formulas and of what a section is: the section
statistics (:mod:`textile_dsl.stats.sections`) and the tow loci (:mod:`textile_dsl.export.loci`)
both cut a specimen's occupancy into sections with :func:`grid_sections` and measure them
with :func:`moments_from_records`, so the two agree exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GridSections", "grid_sections", "moments_from_records"]


def moments_from_records(
    key: np.ndarray, rho: np.ndarray, drho: np.ndarray, zlo: np.ndarray, zhi: np.ndarray, nkeys: int
) -> dict[str, np.ndarray]:
    """Centroid, area and principal second moments of sections made of rectangles.

    Record ``r`` is the rectangle ``[rho_r - drho_r/2, rho_r + drho_r/2] x [zlo_r, zhi_r]``
    of section ``key[r]``.  Moments are exact for that union of rectangles.

    Parameters
    ----------
    key : ndarray of int, (R,)
        Section index of each record, in ``[0, nkeys)``.
    rho, drho, zlo, zhi : ndarray of float, (R,)
    nkeys : int

    Returns
    -------
    dict
        ``area, rho, z, aspect, angle, npts`` arrays of length ``nkeys``
        (NaN where a section has zero area).

    Notes
    -----
    Two ``np.bincount`` passes (centroids, then central moments): O(R).

    Examples
    --------
    Two rectangles 1 mm wide and 0.5 mm high side by side: a 2 x 0.5 section.

    >>> m = moments_from_records(np.zeros(2, int), np.array([0.5, 1.5]), np.ones(2),
    ...                          np.zeros(2), np.full(2, 0.5), 1)
    >>> float(m["area"][0]), float(m["rho"][0]), float(m["z"][0]), round(float(m["aspect"][0]), 6)
    (1.0, 1.0, 0.25, 4.0)
    """
    h = np.maximum(zhi - zlo, 0.0)
    w = h * drho
    area = np.bincount(key, weights=w, minlength=nkeys)
    npts = np.bincount(key, minlength=nkeys).astype(np.int32)
    with np.errstate(invalid="ignore", divide="ignore"):
        rc = np.bincount(key, weights=w * rho, minlength=nkeys) / area
        zc = np.bincount(key, weights=drho * 0.5 * (zhi * zhi - zlo * zlo), minlength=nkeys) / area
        dr = rho - rc[key]
        a_lo = zlo - zc[key]
        a_hi = zhi - zc[key]
        crr = np.bincount(key, weights=w * (dr * dr + drho * drho / 12.0), minlength=nkeys) / area
        # cubes as products: numpy's power of a negative base is ~100 ns per element here and its
        # last bits depend on the CPU's SIMD variant; a * a * a is fast and the same everywhere
        cubes = a_hi * a_hi * a_hi - a_lo * a_lo * a_lo
        czz = np.bincount(key, weights=drho * cubes / 3.0, minlength=nkeys) / area
        crz = np.bincount(key, weights=drho * dr * 0.5 * (a_hi * a_hi - a_lo * a_lo), minlength=nkeys) / area
        half_tr = 0.5 * (crr + czz)
        rad = np.sqrt((0.5 * (crr - czz)) ** 2 + crz * crz)
        lmax = half_tr + rad
        lmin = half_tr - rad
        aspect = np.sqrt(lmax / np.maximum(lmin, 1e-300))
        angle = np.degrees(0.5 * np.arctan2(2.0 * crz, crr - czz))
    angle = np.where(angle <= -90.0, angle + 180.0, angle)
    bad = ~(area > 0)
    for arr in (rc, zc, aspect, angle):
        arr[bad] = np.nan
    return {"area": area, "rho": rc, "z": zc, "aspect": aspect, "angle": angle, "npts": npts}


@dataclass(frozen=True)
class GridSections:
    """The sections of an occupancy, one per (tow, grid line) it occupies, and their moments.

    Attributes
    ----------
    key : ndarray of int64, (R,)
        Section index of each occupancy record, in ``[0, K)``.
    tow, line : ndarray of int64, (K,)
        Tow and grid line (the index along the tow's marching axis) of each section,
        sorted by (tow, line).
    weight : ndarray of float, (R,)
        Area (mm^2) each record adds to its section: ``d_rho * max(zhi - zlo, 0)``.
    moments : dict
        :func:`moments_from_records` of the sections (``area, rho, z, aspect, angle, npts``).
    """

    key: np.ndarray
    tow: np.ndarray
    line: np.ndarray
    weight: np.ndarray
    moments: dict[str, np.ndarray]

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Area-weighted mean per section of a per-record quantity (NaN where the area is zero)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return (
                np.bincount(self.key, weights=self.weight * values, minlength=len(self.tow))
                / self.moments["area"]
            )


def grid_sections(specimen, occ) -> GridSections:
    """Cut occupancy records of ``specimen`` into tow sections and measure their moments.

    A tow marched along x (``tow_axis`` 0) has a section on every grid row ``i`` it
    occupies, one marched along y on every grid column ``j``.  Record ``(tow, i, j, zlo, zhi)``
    is the rectangle ``d_rho x (zhi - zlo)`` of its section at ``rho = p . n`` (``n`` the tow
    normal, ``p`` the grid point), with ``d_rho = dy |n_y|`` (``dx |n_x|`` for ``tow_axis`` 1):
    the section projected onto the plane normal to the tow.

    Parameters
    ----------
    specimen : Specimen
        Gives the grid (``x``, ``y``, ``spacing``) and the topology (tow axes and normals).
    occ : Occupancy
        The records, e.g. ``specimen.occ`` or ``specimen.trial``.

    Returns
    -------
    GridSections

    Notes
    -----
    O(R + N_t L) for R records and N_t tows: the ``tow * L + line`` keys (``L = max(N_x, N_y)``)
    counted in a table of all (tow, line) pairs, then :func:`moments_from_records`.

    Examples
    --------
    >>> import textile_dsl
    >>> spec = textile_dsl.generate(textile_dsl.compile(textile_dsl.load("plain_weave")), rng=1)
    >>> sec = grid_sections(spec, spec.occ)
    >>> bool(np.all(np.diff(sec.tow * 10**6 + sec.line) > 0)), bool(np.all(sec.moments["area"] > 0))
    (True, True)
    """
    topo = specimen.topology
    x = np.asarray(specimen.x, dtype=float)
    y = np.asarray(specimen.y, dtype=float)
    dx, dy = specimen.spacing
    axis_t = np.asarray(topo.tow_axis, dtype=np.int64)
    n_t = np.asarray(topo.tow_normal, dtype=float).reshape(-1, 2)
    tow = np.asarray(occ.tow, dtype=np.int64)
    i = np.asarray(occ.i, dtype=np.int64)
    j = np.asarray(occ.j, dtype=np.int64)
    zlo = np.asarray(occ.zlo, dtype=float)
    zhi = np.asarray(occ.zhi, dtype=float)
    ax = axis_t[tow]
    L = max(len(x), len(y))
    key_full = tow * L + np.where(ax == 0, i, j)
    # the sorted distinct sections and each record's index among them: np.unique's result,
    # counted in a table of all (tow, line) pairs instead of sorted (issue 13)
    present = np.bincount(key_full, minlength=topo.n_tows * L) > 0
    uniq = np.flatnonzero(present)
    key = (np.cumsum(present) - 1)[key_full]
    nrec = n_t[tow]
    rho = x[i] * nrec[:, 0] + y[j] * nrec[:, 1]
    drho = np.where(ax == 0, dy * np.abs(nrec[:, 1]), dx * np.abs(nrec[:, 0]))
    m = moments_from_records(key, rho, drho, zlo, zhi, len(uniq))
    weight = np.maximum(zhi - zlo, 0.0) * drho
    return GridSections(key=key, tow=uniq // L, line=uniq % L, weight=weight, moments=m)
