"""Periodic-deviation specimens have no seam: the correction steps wrap around the faces (issue 11).

The check is the definition of a seam: a periodic specimen S1 of one cell, tiled twice, is compared
with the specimen S2 that the pipeline makes of the tiled trial sections on two cells (the trial
step monkeypatched to return S1's sections translated onto S2's tows).  The seam of S1's faces is
an interior line of S2, so S2 equals S1 tiled, grid point by grid point and to float round-off,
if and only if no correction step (edge retreat, cycles, z-ordering, smoothing) treats a face as an
end.  Before the wrap-around the differences reached 0.5-4 um at about 1 100 of the plain weave's
1 600 grid points (open-ended smoothing; the RMSD rescaling per specimen tow).

A periodic specimen holds every torus section once, whole: a tow reaching past a side face has
its part beyond the face in the box at the opposite face (as records of the specimen tow that
continues it there, or of its own tow where no translate of it is a specimen tow), so the
material of each genus is the sum of its torus sections' areas.
"""

import numpy as np
import pytest

import textile_dsl
from textile_dsl._util import bundled_names
from textile_dsl.generator import pipeline
from textile_dsl.generator.grid import make_grid
from textile_dsl.generator.trial import tow_geometry

ROUND_OFF = 1e-10  # mm: the pipeline's arithmetic on translated inputs (measured <= 1.1e-12)


def _tiled_trial(topo1, topo2, g1, g2, sec1, real_trial):
    """S1's trial sections translated onto the sections of S2's tows (same values, centre shifted)."""
    sec2, info = real_trial(topo2, g2, np.random.SeedSequence(0), periodic=True)
    L1 = (float(topo1.size[0]), float(topo1.size[1]))
    st1 = np.searchsorted(sec1.tow, np.arange(topo1.n_tows))
    st2 = np.searchsorted(sec2.tow, np.arange(topo2.n_tows))
    geo1 = [tow_geometry(topo1, g1, m) for m in range(topo1.n_tows)]
    idx = np.empty(len(sec2.tow), np.int64)
    shift = np.empty(len(sec2.tow))
    for m2 in range(topo2.n_tows):
        ax, rows, _, nom, _, _ = tow_geometry(topo2, g2, m2)
        Lc = L1[1 - ax]
        cand = [
            m
            for m in range(topo1.n_tows)
            if topo1.genus[m] == topo2.genus[m2]
            and int(topo1.tow_axis[m]) == ax
            and np.allclose(topo1.tow_direction[m], topo2.tow_direction[m2])
        ]
        for r2 in rows:
            r1 = r2 % g1.n(ax)
            for m1 in cand:  # the S1 tow through the translate of S2's centreline point
                d = nom[r2] - geo1[m1][3][r1]
                k = np.round(d / Lc)
                if abs(d - k * Lc) < 1e-5:
                    break
            else:
                raise AssertionError(f"no translate of tow {m2} row {r2}")
            idx[st2[m2] + r2] = st1[m1] + r1
            shift[st2[m2] + r2] = k * Lc
    sec2.values = sec1.values[:, idx].copy()
    sec2.deviation = sec1.deviation[:, idx].copy()
    sec2.centre = sec1.centre[idx] + shift
    return sec2, info


def _pair(monkeypatch, name, cells2, seed=3):
    """(S1, S2, topologies, grids): S1 periodic of one cell, S2 from its trial tiled onto ``cells2``."""
    arch = textile_dsl.load(name)
    topo1, topo2 = textile_dsl.compile(arch, cells=(1, 1)), textile_dsl.compile(arch, cells=cells2)
    g1, g2 = make_grid(topo1.size), make_grid(topo2.size)
    real = pipeline.trial_sections
    seen = {}

    def keep(*a, **k):
        seen["sec"], info = real(*a, **k)
        return seen["sec"], info

    monkeypatch.setattr(pipeline, "trial_sections", keep)
    s1 = pipeline.generate(topo1, rng=seed, periodic=True, keep_trial=True)
    sec2, info = _tiled_trial(topo1, topo2, g1, g2, seen["sec"], real)
    monkeypatch.setattr(pipeline, "trial_sections", lambda *a, **k: (sec2, dict(info)))
    s2 = pipeline.generate(topo2, rng=seed, periodic=True, keep_trial=True)
    monkeypatch.setattr(pipeline, "trial_sections", real)
    return s1, s2, topo1, topo2, g1, g2


def _tile_mismatch(o1, o2, topo1, topo2, g1, g2):
    """Largest |z| difference (mm) between S2's records in each tile and S1's, or inf if the
    records do not correspond one to one (a record more or less, another genus at a point)."""
    nx, ny = g1.nx, g1.ny
    k1 = o1.i.astype(np.int64) * ny + o1.j
    ge1 = np.asarray(topo1.genus)[o1.tow]
    a = np.lexsort((o1.zlo, ge1, k1))
    worst = 0.0
    for ti in range(g2.nx // nx):
        for tj in range(g2.ny // ny):
            sel = (o2.i // nx == ti) & (o2.j // ny == tj)
            k2 = (o2.i[sel] % nx).astype(np.int64) * ny + o2.j[sel] % ny
            ge2 = np.asarray(topo2.genus)[o2.tow[sel]]
            lo2, hi2 = o2.zlo[sel], o2.zhi[sel]
            b = np.lexsort((lo2, ge2, k2))
            if len(a) != len(b) or not (np.array_equal(k1[a], k2[b]) and np.array_equal(ge1[a], ge2[b])):
                return np.inf
            d = max(np.abs(o1.zlo[a] - lo2[b]).max(), np.abs(o1.zhi[a] - hi2[b]).max())
            worst = max(worst, float(d))
    return worst


@pytest.mark.parametrize("name", bundled_names())
@pytest.mark.parametrize("cells2", [(2, 1), (1, 2)])
def test_periodic_specimen_tiled_twice_has_no_seam(monkeypatch, name, cells2):
    s1, s2, topo1, topo2, g1, g2 = _pair(monkeypatch, name, cells2)
    assert _tile_mismatch(s1.trial, s2.trial, topo1, topo2, g1, g2) <= ROUND_OFF
    assert _tile_mismatch(s1.occ, s2.occ, topo1, topo2, g1, g2) <= ROUND_OFF
    assert s1.stats.order_errors == 0 and s2.stats.order_errors == 0


def test_open_chains_and_box_corrections_would_show_the_seam(monkeypatch):
    """The comparison can fail: the same tiled trial through box-bounded smoothing (the RMSD
    conserved per specimen tow, the moving box truncated at the faces) leaves a seam."""
    from textile_dsl.generator import smoothing

    real = smoothing.smooth_surfaces

    def boxed(*a, torus=None, **k):
        return real(*a, **k)

    monkeypatch.setattr(pipeline, "smooth_surfaces", boxed)
    s1, s2, topo1, topo2, g1, g2 = _pair(monkeypatch, "plain_weave", (2, 1))
    assert _tile_mismatch(s1.trial, s2.trial, topo1, topo2, g1, g2) <= ROUND_OFF
    assert _tile_mismatch(s1.occ, s2.occ, topo1, topo2, g1, g2) > 1e-4


@pytest.mark.parametrize("name", bundled_names())
def test_periodic_homogenization_of_the_tiled_specimen(monkeypatch, name):
    """Exact periodicity, seen by the FFT solver: the voxel image of S2 is S1's tiled twice, so
    the periodic effective stiffness of the two-cell specimen is that of the one-cell specimen (to
    the solver's tolerance)."""
    from textile_dsl.analysis.homogenize import homogenize, materials_for
    from textile_dsl.export.voxel_model import specimen_model

    s1, s2, topo1, topo2, g1, g2 = _pair(monkeypatch, name, (2, 1))
    nz = 3
    m1 = specimen_model(s1, voxels=(g1.nx // 2, g1.ny // 2, nz))
    m2 = specimen_model(s2, voxels=(g2.nx // 2, g2.ny // 2, nz))
    n = m1.phase.shape[0]
    assert np.array_equal(m2.phase[:n], m1.phase) and np.array_equal(m2.phase[n:], m1.phase)
    # unit vectors from centroid slopes; 1e-6 since the triaxial braid's nominal lines repeat only
    # to 1e-7 mm (its cell width has 8 digits)
    np.testing.assert_allclose(m2.fibre[n:], m1.fibre, atol=1e-6)
    mats = materials_for(s1, None)
    r1 = homogenize(m1, mats, tol=1e-8)
    r2 = homogenize(m2, mats, tol=1e-8)
    np.testing.assert_allclose(r2.stiffness, r1.stiffness, rtol=1e-5, atol=1e-5 * np.abs(r1.stiffness).max())


@pytest.mark.parametrize("name", bundled_names())
def test_periodic_specimen_holds_every_torus_section_once(name):
    """Per genus, the discrete area of the records (trial and corrected) is the sum of the areas A
    of the distinct torus sections (genus, loop, position), to 1e-9: nothing clipped, nothing
    twice."""
    from textile_dsl.generator.trial import periodic_loops, trial_sections

    topo = textile_dsl.compile(textile_dsl.load(name), cells=(1, 1))
    g = make_grid(topo.size)
    sec, _ = trial_sections(topo, g, np.random.SeedSequence(3), periodic=True)
    loops = periodic_loops(topo, g)
    gen = np.asarray(topo.genus)
    pos = np.concatenate(loops.position)
    key = np.stack([gen[sec.tow], loops.loop[sec.tow], pos], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    want = np.bincount(gen[sec.tow[first]], sec.values[2][first], minlength=len(topo.genus_names))
    spec = textile_dsl.generate(topo, rng=3, periodic=True, keep_trial=True)
    n = np.asarray(topo.tow_normal)
    ax = np.asarray(topo.tow_axis)
    nperp = np.abs(np.where(ax == 0, n[:, 1], n[:, 0]))
    dc = np.where(ax == 0, g.dy, g.dx)
    for occ in (spec.trial, spec.occ):
        got = np.bincount(gen[occ.tow], (occ.zhi - occ.zlo) * (dc * nperp)[occ.tow], minlength=len(want))
        np.testing.assert_allclose(got, want, rtol=1e-9)
