"""Reference-period collation (Section 3.1, Eq. 3): systematic curves, deviations, sigma, zeta.

Every section of every tow of a genus is mapped onto the genus' *reference
period*: its profile argument ``s_local = p . d - tow_phase`` (mm) taken modulo
the genus period ``P`` and binned onto ``N_phi`` points ``phi_k = (k + o) P / N_phi``
(nearest point), shifted by the circular mean of the sections' fractional
positions so that the points sit on the samples (a cell-centred grid puts them
at half steps).  By default ``N_phi = round(P / ds)`` with ``ds`` the along-tow
grid step, so for grid-aligned phases every section falls exactly on a point.

* Systematic curve ``<v>_k``: mean of the variable over all sections (all tows
  of the genus, all specimens) in bin ``k``; bins left empty are filled by
  periodic linear interpolation.
* Deviation ``dv = v - <v>(s_local)`` (periodic linear interpolation of the
  curve at the section's exact ``s_local``).
* ``sigma``: root mean square of the deviations pooled over all sections of the
  genus.
* ``zeta``: from the pooled autocorrelation of the deviations along each tow
  (lags between sections of the same tow only, no wrap-around, no per-tow mean
  removed): ``C(k) = sum dv(t) dv(t+k) / N(k)`` over all pairs ``k`` grid lines
  apart, ``R(k) = C(k) / C(0)``, ``d_k = k ds``.  Lags with fewer than
  ``min_pairs`` pairs are not used.  Let ``k1`` be the first lag with
  ``R(k1) < exp(-1)``; ``zeta`` is the least-squares slope through the origin
  of ``log R`` against ``d`` over ``k = 1..k1`` (lags with ``R <= 0`` dropped)::

      zeta = - sum d_k^2 / sum d_k log R(k)

  which is exact for ``R(d) = exp(-d / zeta)``.  If ``R`` never falls below
  ``exp(-1)`` within the usable lags (tows shorter than about ``zeta`` plus the
  pair threshold), the same fit over all usable lags is returned and flagged
  ``"extrapolated"``; if fewer than two usable lags exist ``zeta`` is NaN.

Sampling uncertainties are delete-one-group jackknife standard errors over
``n_groups`` contiguous groups of specimens (the systematic curves are held at
the ensemble values).

Notes
-----
Binning is ``np.bincount``; the lag sums are computed for all lags at once by
zero-padded FFTs of the (tow x line) deviation and mask arrays: O(n log n) in
the number of sections.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from textile_dsl.errors import OptionError
from textile_dsl.geometry import ellipse_height
from textile_dsl.language.model import VARIABLES
from textile_dsl.stats.sections import SectionStats

__all__ = [
    "CURVE_SCALE",
    "CURVE_TOLERANCE",
    "GenusCollation",
    "Collation",
    "collate",
    "fit_zeta",
    "fit_zetas",
    "lag_sums",
    "periodic_interp",
    "curve_tolerances",
    "tow_thickness",
]

#: What the deviation of each variable's systematic curve is measured in (issue 12): the locus
#: (xi, z) in tow thicknesses, area and aspect ratio relative to their period means, the angle in
#: degrees.  See :meth:`GenusCollation.curve_scale`.
CURVE_SCALE: dict[str, str] = {
    "xi": "tow thickness",
    "z": "tow thickness",
    "area": "mean area",
    "aspect": "mean aspect ratio",
    "angle": "deg",
}
#: Default tolerance of each systematic curve, in the unit of :data:`CURVE_SCALE` (ours, issue 12):
#: 2 % of the tow thickness for the locus, 2 % of the mean for area and aspect, 0.5 deg for the angle.
CURVE_TOLERANCE: dict[str, float] = {"xi": 0.02, "z": 0.02, "area": 0.02, "aspect": 0.02, "angle": 0.5}


def curve_tolerances(tol=None) -> dict[str, float]:
    """Per-variable curve tolerances: :data:`CURVE_TOLERANCE` updated by ``tol``.

    ``tol`` is None (the defaults), a mapping ``variable -> tolerance`` (the others keep their
    default), or one number, which sets the relative tolerances (xi, z, area, aspect) and leaves
    the angle's (in degrees) at its default.

    Examples
    --------
    >>> curve_tolerances(0.01)["z"], curve_tolerances(0.01)["angle"]
    (0.01, 0.5)
    >>> curve_tolerances({"angle": 0.3})["angle"], curve_tolerances()["area"]
    (0.3, 0.02)
    """
    out = dict(CURVE_TOLERANCE)
    if tol is None:
        return out
    if isinstance(tol, dict):
        bad = [k for k in tol if k not in out]
        if bad:
            raise OptionError(f"unknown variable(s) {', '.join(bad)} in the curve tolerances")
        out.update({k: float(v) for k, v in tol.items()})
        return out
    for k in ("xi", "z", "area", "aspect"):
        out[k] = float(tol)
    return out


E_INV = float(np.exp(-1.0))


def periodic_interp(curve: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Periodic linear interpolation of ``curve`` (values at integer u) at real ``u``."""
    n = len(curve)
    u = np.mod(np.asarray(u, dtype=float), n)
    k0 = np.floor(u).astype(np.int64) % n
    f = u - np.floor(u)
    return (1.0 - f) * curve[k0] + f * curve[(k0 + 1) % n]


def _fill_periodic(curve: np.ndarray) -> np.ndarray:
    ok = np.isfinite(curve)
    if ok.all() or not ok.any():
        return curve
    n = len(curve)
    idx = np.arange(n)
    xp = idx[ok]
    fp = curve[ok]
    xp2 = np.concatenate([xp - n, xp, xp + n])
    fp2 = np.concatenate([fp, fp, fp])
    return np.interp(idx, xp2, fp2)


def lag_sums(dev: np.ndarray, mask: np.ndarray, max_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-row lagged product sums and pair counts along axis 1, lags 0..max_lag.

    Parameters
    ----------
    dev, mask : ndarray, (rows, L)
        Deviations (any value where ``mask`` is false) and validity.
    max_lag : int

    Returns
    -------
    S, N : ndarray, (rows, max_lag + 1)
        ``S[r, k] = sum_t dev[r,t] dev[r,t+k]`` over valid pairs, ``N`` their number.

    Notes
    -----
    Zero-padded real FFT (no wrap-around): O(rows L log L).
    """
    rows, L = dev.shape
    x = np.where(mask, dev, 0.0)
    m = mask.astype(float)
    nfft = 1 << int(np.ceil(np.log2(max(2 * L, 2))))
    fx = np.fft.rfft(x, nfft, axis=1)
    fm = np.fft.rfft(m, nfft, axis=1)
    S = np.fft.irfft(fx * np.conj(fx), nfft, axis=1)[:, : max_lag + 1]
    N = np.fft.irfft(fm * np.conj(fm), nfft, axis=1)[:, : max_lag + 1]
    return S, np.rint(N)


def fit_zeta(S: np.ndarray, N: np.ndarray, ds: float, min_pairs: int = 20) -> dict:
    """Correlation length from pooled lag sums (see the module docstring for the estimator).

    Parameters
    ----------
    S, N : ndarray, (K + 1,)
        Pooled lagged product sums and pair counts for lags 0..K.
    ds : float
        Along-tow distance of one lag (mm).
    min_pairs : int
        Lags with fewer pairs are not used (nor any longer lag).

    Returns
    -------
    dict
        ``zeta`` (mm, NaN if undefined), ``status`` ("ok", "extrapolated" or
        "undefined"), ``lags_used`` (k1), ``R`` (autocorrelation, NaN for
        unusable lags), ``d`` (lag distances).
    """
    S = np.asarray(S, dtype=float)
    N = np.asarray(N, dtype=float)
    K = len(S) - 1
    d = np.arange(K + 1) * ds
    R = np.full(K + 1, np.nan)
    usable = N >= max(min_pairs, 1)
    if not usable[0] or S[0] <= 0:
        return {"zeta": float("nan"), "status": "undefined", "lags_used": 0, "R": R, "d": d}
    # usable lags: a contiguous run from 0
    stop = int(np.argmin(usable)) if not usable.all() else K + 1
    c0 = S[0] / N[0]
    R[:stop] = S[:stop] / N[:stop] / c0
    below = np.nonzero(R[1:stop] < E_INV)[0]
    if below.size:
        k1 = int(below[0]) + 1
        status = "ok"
    else:
        k1 = stop - 1
        status = "extrapolated"
    ks = np.arange(1, k1 + 1)
    ks = ks[R[ks] > 0]
    if ks.size == 0:  # R <= 0 already at the first lag: correlation shorter than one grid step
        return {"zeta": float("nan"), "status": "undefined", "lags_used": int(k1), "R": R, "d": d}
    dk = d[ks]
    lr = np.log(R[ks])
    denom = float(np.sum(dk * lr))
    zeta = float(-np.sum(dk * dk) / denom) if denom < 0 else float("inf")
    return {"zeta": zeta, "status": status, "lags_used": int(k1), "R": R, "d": d}


def fit_zetas(S: np.ndarray, N: np.ndarray, ds: float, min_pairs: int = 20) -> np.ndarray:
    """Correlation lengths of many lag-sum rows: ``fit_zeta(S[r], N[r], ds, min_pairs)["zeta"]``.

    Parameters
    ----------
    S, N : ndarray, (rows, K + 1)
        Lagged product sums and pair counts, one row per fit.
    ds : float
        Along-tow distance of one lag (mm).
    min_pairs : int

    Returns
    -------
    ndarray, (rows,)
        The same numbers, bit for bit, as :func:`fit_zeta` row by row (NaN undefined, inf for
        no decay).

    Notes
    -----
    The element-wise steps run on all rows at once and one Python step per row forms its two
    sums; the ensemble collation fits one length per specimen and per jackknife group, thousands
    of short fits (issue 13).
    """
    S = np.asarray(S, dtype=float)
    N = np.asarray(N, dtype=float)
    n, width = S.shape
    out = np.full(n, np.nan)
    if width == 0:
        return out
    usable = N >= max(min_pairs, 1)
    ok = usable[:, 0] & ~(S[:, 0] <= 0)
    stop = np.where(usable.all(axis=1), width, np.argmin(usable, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        R = S / N / (S[:, 0] / N[:, 0])[:, None]
    lag = np.arange(width)
    below = (R < E_INV) & (lag >= 1) & (lag < stop[:, None])
    k1 = np.where(below.any(axis=1), np.argmax(below, axis=1), stop - 1)
    for r in np.flatnonzero(ok).tolist():
        k = int(k1[r]) + 1
        Rk = R[r, 1:k]
        pos = Rk > 0
        ks, Rk = lag[1:k][pos], Rk[pos]
        if ks.size == 0:
            continue
        dk = ks * ds
        denom = float((dk * np.log(Rk)).sum())  # ndarray.sum: np.sum's reduction, less overhead
        out[r] = float(-(dk * dk).sum() / denom) if denom < 0 else float("inf")
    return out


def tow_thickness(genus) -> float:
    """Nominal tow thickness (mm): height of the ellipse of the genus' mean target area and aspect."""
    a = genus.target_profile("area").mean()
    ar = genus.target_profile("aspect").mean()
    return float(ellipse_height(a, ar))


@dataclass
class GenusCollation:
    """Collated statistics of one genus (one procedure, one ensemble).

    Attributes
    ----------
    genus : str
    period : float
        Reference period P (mm).
    n_phi : int
    phi : ndarray, (n_phi,)
        Reference-period points (mm).
    ds : float
        Along-tow grid step (mm).
    counts : ndarray, (n_phi,)
        Sections collated onto each point.
    curves : dict[str, ndarray]
        Systematic curves <v>_k.
    curve_se : dict[str, ndarray]
        Standard error of each <v>_k (bin standard deviation / sqrt(count)),
        the sampling noise of the curve.
    input_curves : dict[str, ndarray]
        The genus' profiles evaluated at ``phi`` (the generator's input).
    target_curves : dict[str, ndarray]
        The genus' target profiles at ``phi`` (what the output should show; the input curves
        when the file gives no separate input).
    sigma, zeta : dict[str, float]
        Pooled RMSD and correlation length per variable.
    sigma_se, zeta_se : dict[str, float]
        Jackknife standard errors.
    zeta_status : dict[str, str]
    autocorrelation : dict[str, dict]
        ``R`` and ``d`` arrays (pooled) per variable.
    specimen_sigma, specimen_zeta : dict[str, ndarray]
        Per-specimen RMSD (about the ensemble curve) and correlation length.
    n_sections, n_clipped : int
    thickness : float
        Nominal tow thickness (mm), see :func:`tow_thickness`.
    mean_area, mean_aspect : float
        Period means of the target area (mm^2) and aspect ratio curves.
    """

    genus: str
    period: float
    n_phi: int
    phi: np.ndarray
    ds: float
    counts: np.ndarray
    curves: dict = field(default_factory=dict)
    curve_se: dict = field(default_factory=dict)
    input_curves: dict = field(default_factory=dict)
    target_curves: dict = field(default_factory=dict)
    sigma: dict = field(default_factory=dict)
    zeta: dict = field(default_factory=dict)
    sigma_se: dict = field(default_factory=dict)
    zeta_se: dict = field(default_factory=dict)
    zeta_status: dict = field(default_factory=dict)
    autocorrelation: dict = field(default_factory=dict)
    specimen_sigma: dict = field(default_factory=dict)
    specimen_zeta: dict = field(default_factory=dict)
    n_sections: int = 0
    n_clipped: int = 0
    thickness: float = float("nan")
    mean_area: float = float("nan")
    mean_aspect: float = float("nan")

    def curve_scale(self, variable: str) -> float:
        """The unit curve deviations of ``variable`` are measured in (:data:`CURVE_SCALE`).

        The tow thickness for xi and z (mm), the mean area (mm^2), the mean aspect ratio, and
        1 for the angle (deviations in degrees).
        """
        if variable in ("xi", "z"):
            return float(self.thickness)
        if variable == "area":
            return float(self.mean_area)
        if variable == "aspect":
            return float(self.mean_aspect)
        return 1.0

    def reference_curve(self, variable: str) -> np.ndarray:
        """The curve the output is compared with: the target, else the input."""
        return self.target_curves.get(variable, self.input_curves[variable])

    def curve_error(self, variable: str, reference=None) -> float:
        """max_k |<v>_k(output) - <v>_k(reference)| over the reference period (default: the target)."""
        ref = self.reference_curve(variable) if reference is None else reference
        return float(np.nanmax(np.abs(self.curves[variable] - ref)))

    def curve_bias(self, variable: str) -> float:
        """RMS over the period of (output - target) with the sampling noise removed:
        ``sqrt(max(0, mean((out - target)^2) - mean(se^2)))``."""
        d2 = np.nanmean((self.curves[variable] - self.reference_curve(variable)) ** 2)
        return float(np.sqrt(max(0.0, d2 - np.nanmean(self.curve_se[variable] ** 2))))

    def to_dict(self) -> dict:
        def f(v):
            if isinstance(v, np.ndarray):
                return [None if not np.isfinite(x) else float(x) for x in v.astype(float)]
            if isinstance(v, float):
                return None if not np.isfinite(v) else v
            if isinstance(v, dict):
                return {k: f(w) for k, w in v.items()}
            return v

        return {
            k: f(getattr(self, k))
            for k in (
                "genus",
                "period",
                "n_phi",
                "phi",
                "ds",
                "counts",
                "curves",
                "curve_se",
                "input_curves",
                "target_curves",
                "sigma",
                "zeta",
                "sigma_se",
                "zeta_se",
                "zeta_status",
                "specimen_sigma",
                "specimen_zeta",
                "n_sections",
                "n_clipped",
                "thickness",
                "mean_area",
                "mean_aspect",
            )
        }


@dataclass
class Collation:
    """Collated statistics of every genus: ``genera[name] -> GenusCollation``."""

    genera: dict
    n_specimens: int
    variables: tuple

    def __getitem__(self, name: str) -> GenusCollation:
        return self.genera[name]

    def to_dict(self) -> dict:
        return {
            "n_specimens": self.n_specimens,
            "variables": list(self.variables),
            "genera": {k: g.to_dict() for k, g in self.genera.items()},
        }


def _series(stats: SectionStats, sel: np.ndarray):
    """Row (specimen, tow) and column (line offset) of each selected section."""
    spec = stats.specimen[sel].astype(np.int64)
    tow = stats.tow[sel].astype(np.int64)
    line = stats.line[sel].astype(np.int64)
    rkey = spec * (int(tow.max()) + 1 if tow.size else 1) + tow
    urow, row = np.unique(rkey, return_inverse=True)
    lmin = np.full(len(urow), np.iinfo(np.int64).max)
    np.minimum.at(lmin, row, line)
    col = line - lmin[row]
    row_spec = np.zeros(len(urow), np.int64)
    row_spec[row] = spec
    return row, col, row_spec


def collate(
    stats: SectionStats,
    topology,
    variables=VARIABLES,
    n_phi: int | dict | None = None,
    exclude_clipped: bool = True,
    min_pairs: int = 20,
    min_pairs_specimen: int = 10,
    n_groups: int = 20,
    max_lag: int | None = None,
) -> Collation:
    """Reference-period collation of an ensemble's section statistics.

    Parameters
    ----------
    stats : SectionStats
        Sections of one or more specimens (``SectionStats.concat``), all of the
        same topology.
    topology : Topology
    variables : sequence of str
        Subset of :data:`~textile_dsl.language.model.VARIABLES`.
    n_phi : int or dict, optional
        Reference-period points (per genus name if a dict); default
        ``round(P / ds)``.
    exclude_clipped : bool
        Leave out sections cut by the specimen boundary (default).
    min_pairs, min_pairs_specimen : int
        Minimum pair counts of a usable lag (pooled, per specimen).
    n_groups : int
        Jackknife groups of specimens.
    max_lag : int, optional
        Largest lag (grid lines); default the longest tow.

    Returns
    -------
    Collation

    Notes
    -----
    O(n log n) in the number of sections (see the module notes).
    """
    variables = tuple(variables)
    for v in variables:
        if v not in VARIABLES:
            raise OptionError(f"unknown section variable {v!r} (expected one of {', '.join(VARIABLES)})")
    arch = topology.architecture
    n_spec = int(stats.specimen.max()) + 1 if len(stats) else 0
    out = {}
    for gi, gname in enumerate(topology.genus_names):
        gname = str(gname)
        genus = arch.genus(gname)
        P = float(genus.period)
        base = stats.genus == gi
        clipped_n = int(np.count_nonzero(base & stats.clipped))
        sel = base & ~stats.clipped if exclude_clipped else base
        sel &= np.isfinite(stats.area) & (stats.area > 0)
        if not np.any(sel):
            continue
        ds = float(np.median(stats.ds[sel]))
        nphi = n_phi.get(gname) if isinstance(n_phi, dict) else n_phi
        nphi = int(nphi) if nphi else max(1, int(round(P / ds)))
        u = np.mod(stats.s_local[sel], P) / P * nphi
        # align the points with the samples (cell-centred grids put them at half steps): circular mean
        # of the fractional positions, so grid-aligned sections fall exactly on a point
        ang = 2 * np.pi * np.mod(u, 1.0)
        origin = float(np.mod(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()) / (2 * np.pi), 1.0))
        u = np.mod(u - origin, nphi)
        phi = (np.arange(nphi) + origin) * P / nphi
        b = np.floor(u + 0.5).astype(np.int64) % nphi
        counts = np.bincount(b, minlength=nphi)
        row, col, row_spec = _series(stats, sel)
        nrow = int(row.max()) + 1
        L = int(col.max()) + 1
        K = L - 1 if max_lag is None else min(int(max_lag), L - 1)
        mask = np.zeros((nrow, L), bool)
        mask[row, col] = True
        gs = np.arange(n_spec) * min(n_groups, max(n_spec, 1)) // max(n_spec, 1)
        ng = int(gs.max()) + 1 if n_spec else 0
        spec_sel = stats.specimen[sel].astype(np.int64)
        gc = GenusCollation(
            genus=gname,
            period=P,
            n_phi=nphi,
            phi=phi,
            ds=ds,
            counts=counts,
            n_sections=int(np.count_nonzero(sel)),
            n_clipped=clipped_n,
            thickness=tow_thickness(genus),
            mean_area=genus.target_profile("area").mean(),
            mean_aspect=genus.target_profile("aspect").mean(),
        )
        for v in variables:
            vals = stats.variable(v)[sel]
            with np.errstate(invalid="ignore", divide="ignore"):
                curve = np.bincount(b, weights=vals, minlength=nphi) / counts
            curve = _fill_periodic(curve)
            dev = vals - periodic_interp(curve, u)
            gc.curves[v] = curve
            with np.errstate(invalid="ignore", divide="ignore"):
                gc.curve_se[v] = np.sqrt(
                    np.bincount(b, weights=(vals - curve[b]) ** 2, minlength=nphi)
                    / np.maximum(counts - 1, 1)
                    / np.maximum(counts, 1)
                )
            gc.input_curves[v] = np.asarray(genus.profile(v)(phi), dtype=float)
            gc.target_curves[v] = np.asarray(genus.target_profile(v)(phi), dtype=float)
            # RMSD, pooled and per specimen
            ss = np.bincount(spec_sel, weights=dev * dev, minlength=n_spec)
            nn = np.bincount(spec_sel, minlength=n_spec).astype(float)
            gc.sigma[v] = float(np.sqrt(ss.sum() / nn.sum()))
            with np.errstate(invalid="ignore", divide="ignore"):
                gc.specimen_sigma[v] = np.sqrt(ss / nn)
            # autocorrelation: per row lag sums, then per specimen
            D = np.zeros((nrow, L))
            D[row, col] = dev
            S, N = lag_sums(D, mask, K)
            Ssp = np.zeros((n_spec, K + 1))
            Nsp = np.zeros((n_spec, K + 1))
            np.add.at(Ssp, row_spec, S)
            np.add.at(Nsp, row_spec, N)
            fz = fit_zeta(Ssp.sum(0), Nsp.sum(0), ds, min_pairs)
            gc.zeta[v] = fz["zeta"]
            gc.zeta_status[v] = fz["status"]
            gc.autocorrelation[v] = {"d": fz["d"], "R": fz["R"], "lags_used": fz["lags_used"]}
            gc.specimen_zeta[v] = fit_zetas(Ssp, Nsp, ds, min_pairs_specimen)
            # jackknife over groups of specimens
            if ng >= 2:
                Sg = np.zeros((ng, K + 1))
                Ng = np.zeros((ng, K + 1))
                np.add.at(Sg, gs, Ssp)
                np.add.at(Ng, gs, Nsp)
                ssg = np.bincount(gs, weights=ss, minlength=ng)
                nng = np.bincount(gs, weights=nn, minlength=ng)
                sig_j = np.sqrt((ssg.sum() - ssg) / (nng.sum() - nng))
                zet_j = fit_zetas(Sg.sum(0) - Sg, Ng.sum(0) - Ng, ds, min_pairs)
                gc.sigma_se[v] = _jack_se(sig_j)
                gc.zeta_se[v] = _jack_se(zet_j)
            else:
                gc.sigma_se[v] = float("nan")
                gc.zeta_se[v] = float("nan")
        out[gname] = gc
    return Collation(genera=out, n_specimens=n_spec, variables=variables)


def _jack_se(theta: np.ndarray) -> float:
    theta = theta[np.isfinite(theta)]
    g = len(theta)
    if g < 2:
        return float("nan")
    return float(np.sqrt((g - 1) / g * np.sum((theta - theta.mean()) ** 2)))
