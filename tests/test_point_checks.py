"""Cycle breaking and verification at grid points against exhaustive per-point references (issue 13).

The cycle breaking tests only the distinct sets of cohabiting tows (``cyclic_sets``) and, after a
pass that removed records, only the points that were cyclic before; the verification counts its
pairs in blocks of points without building the pair table.  Here both are compared with the
exhaustive computations on the records of every bundled architecture, under random O^(z) tables
that make cycles at many points.
"""

from __future__ import annotations

import numpy as np
import pytest

from textile_dsl._util import bundled_names
from textile_dsl.api import load
from textile_dsl.generator import cycles as cycles_mod
from textile_dsl.generator import generate
from textile_dsl.generator.verify import check_occupancy
from textile_dsl.geometry import Z_TOL
from textile_dsl.topology.compiler import compile_topology
from textile_dsl.topology.cycles import on_cycle


def _random_oz(rng, n, density):
    O = np.zeros((n, n), np.int8)
    iu = np.triu_indices(n, 1)
    O[iu] = rng.choice([-1, 0, 1], size=len(iu[0]), p=[density / 2, 1 - density, density / 2])
    return O - O.T


def _exhaustive(rec, Oz, ny):
    """Grid point ids of the points with a cycle, and of those with a cycle through a record of
    positive length: every point of three or more records, one (k, k) matrix each."""
    key = rec.i.astype(np.int64) * ny + rec.j
    pts, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    o = np.argsort(inv, kind="stable")
    start = np.cumsum(cnt) - cnt
    cyclic, bad = [], []
    for k in np.unique(cnt[cnt >= 3]):
        sel = np.flatnonzero(cnt == k)
        I = o[start[sel][:, None] + np.arange(k)]
        T = rec.tow[I]
        cyc = on_cycle(Oz[T[:, :, None], T[:, None, :]] == 1)
        cyclic.append(pts[sel][cyc.any(axis=1)])
        bad.append(pts[sel][(cyc & ((rec.zhi[I] - rec.zlo[I]) > Z_TOL)).any(axis=1)])
    cat = lambda a: np.sort(np.concatenate(a)) if a else np.zeros(0, np.int64)  # noqa: E731
    return cat(cyclic), cat(bad)


@pytest.fixture(scope="module", params=bundled_names())
def records(request):
    """The records of a unit cell as the cycle breaking receives them, and the grid's Ny."""
    seen = []
    real = cycles_mod.break_cycles

    def spy(rec, Oz, ny):
        seen.append((rec.copy(), ny))
        return real(rec, Oz, ny)

    mp = pytest.MonkeyPatch()
    mp.setattr("textile_dsl.generator.pipeline.break_cycles", spy)
    try:
        topo = compile_topology(load(request.param), cells=(2, 1))
        generate(topo, rng=7)
    finally:
        mp.undo()
    ((rec, ny),) = seen
    return request.param, topo.n_tows, rec, ny


@pytest.mark.parametrize("passes", [1, 2, cycles_mod.MAX_PASSES])
def test_break_cycles_resolves_what_the_exhaustive_search_finds(records, passes, monkeypatch):
    name, n, rec0, ny = records
    rng = np.random.default_rng([passes, len(rec0.tow)])
    monkeypatch.setattr(cycles_mod, "MAX_PASSES", passes)
    # a point of three or more records of positive length, if there is one: a 3-cycle is made there
    key = rec0.i.astype(np.int64) * ny + rec0.j
    pts, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    thick = np.bincount(inv, weights=(rec0.zhi - rec0.zlo) > Z_TOL, minlength=len(pts))
    full = np.flatnonzero((cnt >= 3) & (thick == cnt))
    triple = rec0.tow[np.flatnonzero(key == pts[full[0]])[:3]] if len(full) else None
    found = 0
    for density, zero_frac in [(0.5, 0.0), (1.0, 0.2)]:
        Oz = _random_oz(rng, n, density)
        if triple is not None:
            a, b, c = triple
            Oz[a, b], Oz[b, c], Oz[c, a] = 1, 1, 1
            Oz[b, a], Oz[c, b], Oz[a, c] = -1, -1, -1
        rec = rec0.copy()
        z = rng.random(len(rec.tow)) < zero_frac  # zero-length records: cycle members, never "bad"
        rec.zhi[z] = rec.zlo[z]
        rec.sec_area = rec.section_area()
        cyc0, bad0 = _exhaustive(rec, Oz, ny)
        assert cycles_mod.count_cyclic(rec, Oz, ny) == len(bad0)
        out, info = cycles_mod.break_cycles(rec.copy(), Oz, ny)
        assert info["cycle_points"] == len(bad0)
        cyc1, bad1 = _exhaustive(out, Oz, ny)
        # what is reported unresolved is exactly what is left, and nothing became cyclic
        assert info["cycle_unresolved"] == len(bad1) == cycles_mod.count_cyclic(out, Oz, ny)
        assert np.isin(cyc1, cyc0).all()
        # records were only removed, at section edges: every section stays contiguous
        removed = len(rec.tow) - len(out.tow)
        assert info["cycle_records_removed"] == removed
        assert out.sec_count.sum() == len(out.tow) and (out.sec_count <= rec.sec_count).all()
        col = out.col()
        np.testing.assert_array_equal(col, out.sec_col0[out.rec_sec] + _offsets(out.sec_count))
        # sections keep their area (those that lost records by dilation, where a record of positive
        # length is left to dilate; the others are not rescaled)
        area = out.section_area()
        ok = area > 0
        np.testing.assert_allclose(area[ok], rec.sec_area[ok], rtol=1e-12)
        if zero_frac == 0:
            assert ok[rec.sec_area > 0].all()
        found += len(bad0)
    if triple is not None:
        assert found > 0, name  # the search is not vacuous


def _offsets(counts):
    return np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)


@pytest.mark.parametrize("name", bundled_names())
def test_verification_counts_without_pairs_are_those_of_the_pair_table(name):
    topo = compile_topology(load(name), cells=(2, 1))
    spec = generate(topo, rng=7, keep_trial=True)
    genus = np.asarray(topo.genus)
    rng = np.random.default_rng(len(spec.occ.tow))
    fields = ("overlaps", "order_errors", "same_genus_overlaps", "zero_length_errors", "cohabited_pairs")
    for occ, shake in [(spec.occ, 0.0), (spec.trial, 0.0), (spec.occ, 0.05)]:
        d = rng.normal(0.0, shake, len(occ.zlo))
        lo, hi = occ.zlo + d, occ.zhi + d
        z = rng.random(len(hi)) < (0.1 if shake else 0.0)  # and some records of zero length
        hi[z] = lo[z]
        args = (occ.tow, occ.i, occ.j, lo, hi, topo.Oz, genus, len(spec.y))
        full = check_occupancy(*args)
        counts = check_occupancy(*args, pairs=False)
        assert counts.pairs is None
        assert [getattr(counts, f) for f in fields] == [getattr(full, f) for f in fields]
        # O^(z) as the compiler's lazy tables are (indexed [m, n], no flat view): the same counts
        lazy = check_occupancy(*args[:5], _Lookup(np.asarray(topo.Oz)), *args[6:], pairs=False)
        assert [getattr(lazy, f) for f in fields] == [getattr(full, f) for f in fields]
        assert full.overlaps == int(full.pairs.overlapping.sum())
        if shake:
            assert counts.overlaps > 0 and counts.order_errors > 0 and counts.zero_length_errors > 0


class _Lookup:
    """Something indexed ``[m, n]`` with integer arrays, as the compiler's OrderingRules."""

    def __init__(self, O):
        self._O = O
        self.shape = O.shape

    def __getitem__(self, key):
        return self._O[key]
