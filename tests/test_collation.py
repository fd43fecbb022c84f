"""Reference-period collation and the sigma / zeta estimators on synthetic chains of known statistics."""

import numpy as np
import pytest

from textile_dsl.language.model import VARIABLES, Architecture, Genus, Profile
from textile_dsl.stats.collation import collate, fit_zeta, fit_zetas, lag_sums, periodic_interp
from textile_dsl.stats.sections import SectionStats
from textile_dsl.topology.topology import Topology

PERIOD = 6.0


def topology(n_tows, phases, period=PERIOD):
    profiles = {v: Profile.constant(v, 0.0, period) for v in VARIABLES}
    profiles["z"] = Profile(variable="z", period=period, points=[(0.0, 0.1), (period / 2, -0.1)])
    profiles["area"] = Profile.constant("area", 0.3, period)
    profiles["aspect"] = Profile.constant("aspect", 10.0, period)
    g = Genus(name="g", direction=0.0, tows=n_tows, spacing=1.0, period=period, profiles=profiles)
    arch = Architecture(name="t", cell=(period, float(n_tows)), thickness=0.5, genera=[g])
    return Topology(
        architecture=arch,
        cells=(1, 1),
        size=(period, float(n_tows)),
        tow_names=np.array([f"g{k + 1}" for k in range(n_tows)]),
        genus=np.zeros(n_tows, np.int32),
        genus_names=np.array(["g"]),
        tow_index=np.arange(n_tows),
        tow_axis=np.zeros(n_tows, np.int8),
        tow_direction=np.tile([1.0, 0.0], (n_tows, 1)),
        tow_normal=np.tile([0.0, 1.0], (n_tows, 1)),
        tow_offset=np.arange(n_tows) + 0.5,
        tow_phase=np.asarray(phases, float),
        Oz=np.zeros((n_tows, n_tows), np.int8),
        Orho=np.zeros((n_tows, n_tows), np.int8),
        crossings=np.zeros((0, 2), np.int32),
        crossing_xy=np.zeros((0, 2)),
    )


def ar1(rng, rows, L, sigma, zeta, ds):
    phi = np.exp(-ds / zeta)
    e = rng.standard_normal((rows, L)) * sigma
    x = np.empty((rows, L))
    x[:, 0] = e[:, 0]
    c = np.sqrt(1 - phi * phi)
    for t in range(1, L):
        x[:, t] = phi * x[:, t - 1] + c * e[:, t]
    return x


def synthetic_stats(topo, n_spec, L, ds, sigma, zeta, rng, variable="z"):
    """Sections of n_spec specimens: systematic profile + AR(1) deviation of (sigma, zeta)."""
    nt = topo.n_tows
    dev = ar1(rng, n_spec * nt, L, sigma, zeta, ds)
    spec = np.repeat(np.arange(n_spec), nt * L)
    tow = np.tile(np.repeat(np.arange(nt), L), n_spec)
    line = np.tile(np.arange(L), n_spec * nt)
    s = (line + 0.5) * ds  # cell-centred grid, as the generator's
    s_local = s - topo.tow_phase[tow]
    g = topo.architecture.genera[0]
    vals = {v: g.profile(v)(s_local) for v in VARIABLES}
    vals[variable] = vals[variable] + dev.ravel()
    n = len(tow)
    return SectionStats(
        specimen=spec.astype(np.int32),
        tow=tow.astype(np.int32),
        genus=np.zeros(n, np.int32),
        line=line.astype(np.int32),
        s=s,
        s_local=s_local,
        npts=np.full(n, 10, np.int32),
        clipped=np.zeros(n, bool),
        at_edge=np.zeros(n, bool),
        ds=np.full(n, ds),
        **vals,
    )


def test_periodic_interp():
    c = np.array([0.0, 1.0, 4.0])
    assert periodic_interp(c, np.array([0.0, 1.5, 2.5, 3.0, -0.5])) == pytest.approx([0, 2.5, 2.0, 0, 2.0])


def test_fit_zeta_exact_on_exponential():
    ds, zeta = 0.1, 3.0
    k = np.arange(101)
    S = 100.0 * np.exp(-k * ds / zeta)
    res = fit_zeta(S, np.full(101, 100.0), ds)
    assert res["status"] == "ok"
    assert res["zeta"] == pytest.approx(zeta, rel=1e-9)
    assert res["lags_used"] == int(np.floor(zeta / ds)) + 1
    # too few lags to see R fall below 1/e: extrapolated, still exact for an exponential
    N = np.where(k <= 10, 100.0, 5.0)
    res = fit_zeta(S, N, ds)
    assert res["status"] == "extrapolated" and res["zeta"] == pytest.approx(zeta, rel=1e-9)
    assert np.isnan(res["R"][11:]).all()
    # white noise: R(1) <= 0 -> undefined; a single usable lag -> undefined
    assert fit_zeta(np.array([10.0, -1.0, 0.5]), np.full(3, 100.0), ds)["status"] == "undefined"
    assert np.isnan(fit_zeta(np.array([10.0, 5.0]), np.array([100.0, 5.0]), ds)["zeta"])


@pytest.mark.parametrize("min_pairs", [1, 10, 20])
def test_fit_zetas_is_fit_zeta_row_by_row_bit_for_bit(min_pairs):
    """Random lag sums with every branch of the fit: no usable lag, S[0] <= 0 or NaN, pair
    counts that stop early, correlations never below 1/e, negative and zero lags."""
    rng = np.random.default_rng(min_pairs)
    for trial in range(200):
        width, n = int(rng.integers(1, 50)), int(rng.integers(1, 20))
        N = np.rint(rng.uniform(0, 120, (n, width)))
        N[:, 1:] = np.minimum.accumulate(N, axis=1)[:, 1:] * (rng.random((n, width - 1)) > 0.03)
        S = rng.normal(0, 1, (n, width)) + np.exp(-np.arange(width) / rng.uniform(0.3, 30)) * N * 3
        S[rng.random((n, width)) < 0.05] *= -1
        if trial % 5 == 0:
            S[0, 0] = 0.0
        if trial % 7 == 0:
            S[-1, 0] = np.nan
        got = fit_zetas(S, N, 0.1, min_pairs)
        want = np.array([fit_zeta(S[k], N[k], 0.1, min_pairs)["zeta"] for k in range(n)])
        assert got.view(np.int64).tolist() == want.view(np.int64).tolist()


def test_lag_sums_match_direct_loop():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((3, 17))
    m = rng.random((3, 17)) > 0.2
    S, N = lag_sums(x, m, 16)
    for r in range(3):
        for k in range(17):
            a = x[r, : 17 - k] * m[r, : 17 - k]
            b = x[r, k:] * m[r, k:]
            assert S[r, k] == pytest.approx(np.sum(a * b), abs=1e-10)
            assert N[r, k] == np.sum(m[r, : 17 - k] & m[r, k:])


@pytest.mark.parametrize(
    "L,zeta,sigma",
    [
        (240, 1.5, 0.03),  # long: tow 16 zeta
        (60, 4.0, 0.07),  # short: weft of the interlock, 1.5 zeta
        (120, 3.5, 0.021),
    ],
)  # the interlock warp, 3.4 zeta
def test_sigma_and_zeta_recovered(L, zeta, sigma):
    ds = 0.1
    topo = topology(4, phases=[0.0, 1.5, 3.0, 4.5])
    st = synthetic_stats(topo, 200, L, ds, sigma, zeta, np.random.default_rng(L))
    col = collate(st, topo)
    g = col["g"]
    assert g.n_phi == 60
    assert g.sigma["z"] == pytest.approx(sigma, rel=0.03)
    assert g.zeta["z"] == pytest.approx(zeta, rel=0.12)  # SE is ~4% for 200 x 4 tows of 3.4 zeta
    assert g.zeta_status["z"] == "ok"
    # the estimates agree with truth within ~3 jackknife standard errors
    assert abs(g.sigma["z"] - sigma) < 3.5 * g.sigma_se["z"] + 1e-4 * sigma
    assert abs(g.zeta["z"] - zeta) < 3.5 * g.zeta_se["z"] + 0.01 * zeta
    # systematic curve recovered (input z profile) to a few sigma / sqrt(samples per bin)
    tol = 5 * sigma / np.sqrt(g.counts.min())
    assert np.max(np.abs(g.curves["z"] - g.input_curves["z"])) < tol
    # curve standard errors are the bin scatter / sqrt(count); a pure-noise curve has ~zero bias
    assert np.median(g.curve_se["z"]) == pytest.approx(sigma / np.sqrt(np.median(g.counts)), rel=0.1)
    assert g.curve_bias("z") < 1.5 * np.sqrt(np.mean(g.curve_se["z"] ** 2))  # bins are correlated along s
    # deterministic variables: zero deviation
    assert g.sigma["area"] == pytest.approx(0.0, abs=1e-12)
    assert len(g.specimen_sigma["z"]) == 200
    assert np.nanmean(g.specimen_sigma["z"] ** 2) == pytest.approx(sigma**2, rel=0.05)


def test_short_tows_extrapolated_or_undefined():
    ds = 0.1
    topo = topology(4, phases=[0.0, 1.5, 3.0, 4.5])
    st = synthetic_stats(topo, 100, 15, ds, 0.05, 5.0, np.random.default_rng(0))  # 1.5 mm tows, zeta 5 mm
    g = collate(st, topo)["g"]
    assert g.zeta_status["z"] == "extrapolated"
    assert g.zeta["z"] > 1.5  # longer than the tows: only a lower bound is resolvable reliably


def test_curve_estimated_from_few_tows_biases_sigma_not_zeta():
    """Documented bias: one sample per bin from M tows -> sigma^2 (1 - 1/M); R(k) unchanged."""
    ds, zeta, sigma = 0.1, 0.5, 0.04
    M = 4
    period = 400.0  # one period per tow: each bin holds exactly M samples
    topo = topology(M, phases=[0.0] * M, period=period)
    st = synthetic_stats(topo, 1, 4000, ds, sigma, zeta, np.random.default_rng(1))
    g = collate(st, topo)["g"]
    assert g.counts.max() == M
    assert g.sigma["z"] ** 2 == pytest.approx(sigma**2 * (1 - 1 / M), rel=0.05)
    assert g.zeta["z"] == pytest.approx(zeta, rel=0.1)


def test_jackknife_error_matches_replicate_scatter():
    ds, zeta, sigma = 0.1, 2.0, 0.03
    topo = topology(2, phases=[0.0, 3.0])
    sig, se, zet, zse = [], [], [], []
    rng = np.random.default_rng(7)
    for _ in range(25):
        g = collate(synthetic_stats(topo, 40, 60, ds, sigma, zeta, rng), topo, variables=("z",))["g"]
        sig.append(g.sigma["z"])
        se.append(g.sigma_se["z"])
        zet.append(g.zeta["z"])
        zse.append(g.zeta_se["z"])
    assert 0.5 < np.mean(se) / np.std(sig, ddof=1) < 2.0
    assert 0.5 < np.mean(zse) / np.std(zet, ddof=1) < 2.0


def test_cell_centred_samples_with_rounding_fall_on_points():
    """Half-step sample positions and phases like 2.0 - 0.1*k (inexact floats): zero noise -> zero sigma."""
    topo = topology(4, phases=[0.0, 1.7, 3.3, 4.9])
    st = synthetic_stats(topo, 3, 120, 0.1, 0.0, 1.0, np.random.default_rng(0))
    g = collate(st, topo)["g"]
    assert g.sigma["z"] < 1e-12
    assert np.max(np.abs(g.curves["z"] - g.input_curves["z"])) < 1e-12
    assert np.allclose(np.mod(g.phi / 0.1, 1.0), 0.5, atol=1e-6)


def test_clipped_sections_excluded_and_bad_variable():
    topo = topology(2, phases=[0.0, 3.0])
    st = synthetic_stats(topo, 5, 60, 0.1, 0.03, 2.0, np.random.default_rng(2))
    st.clipped[st.tow == 1] = True
    st.z[st.tow == 1] += 10.0  # would wreck sigma if used
    g = collate(st, topo)["g"]
    assert g.n_clipped == 300 and g.n_sections == 300
    assert g.sigma["z"] < 0.1
    from textile_dsl.errors import OptionError

    with pytest.raises(OptionError):
        collate(st, topo, variables=("width",))


def test_generator_markov_chains_recovered():
    """The generator's own discrete-state (Rouwenhorst) chains, through the same estimator."""
    markov = pytest.importorskip("textile_dsl.generator.markov")
    ds, sigma, zeta, L = 0.1, 0.034, 3.65, 120
    rng = np.random.default_rng(5)
    topo = topology(4, phases=[0.0, 1.5, 3.0, 4.5])
    st = synthetic_stats(topo, 150, L, ds, 0.0, 1.0, rng)
    n_states = markov.DEFAULT_STATES
    u = rng.random((len(st) // L, n_states - 1, L))
    dev = markov.sample_rouwenhorst(u, np.exp(-ds / zeta), sigma)
    st.z = st.z + dev.reshape(-1)
    g = collate(st, topo, variables=("z",))["g"]
    assert g.sigma["z"] == pytest.approx(sigma, rel=0.04)
    assert abs(g.zeta["z"] - zeta) < 3.5 * g.zeta_se["z"] + 0.01 * zeta
