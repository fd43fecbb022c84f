"""The cycle breaking removes records in place (issue 13): same records as a subset, no second copy.

``Records.remove`` compacts each record array within its own buffer; it must give the values of
``Records.subset`` with the dropped records masked out, whatever the chunking and the number of
removals, and ``break_cycles`` must hand back its input with the records that it keeps.
"""

from __future__ import annotations

import numpy as np
import pytest

import textile_dsl.generator.discretize as disc
from textile_dsl._util import bundled_names
from textile_dsl.api import load
from textile_dsl.generator import cycles as cycles_mod
from textile_dsl.generator import generate
from textile_dsl.geometry import Z_TOL
from textile_dsl.topology.compiler import compile_topology


@pytest.mark.parametrize("block", [3, 7, disc._BLOCK])
@pytest.mark.parametrize("m", [0, 1, 2, 6, 64, 65, 300])
def test_compact_equals_the_masked_copy(block, m, monkeypatch):
    monkeypatch.setattr(disc, "_BLOCK", block)
    rng = np.random.default_rng([block, m])
    n = 1000
    for drop in (
        np.sort(rng.choice(n, m, replace=False)),
        np.arange(m),  # a run at the start
        np.arange(n - m, n),  # a run at the end
    ):
        a = rng.random(n)
        keep = np.ones(n, bool)
        keep[drop] = False
        want = a[keep]
        got = disc.compact(a, drop)
        np.testing.assert_array_equal(got, want)
        assert got.dtype == a.dtype and len(got) == n - m
        if m <= disc.COMPACT_MAX:  # a handful: moved within the buffer, not copied
            assert np.shares_memory(got, a)


@pytest.fixture(scope="module", params=bundled_names())
def records(request):
    """The records of a unit cell as the cycle breaking receives them (a copy), its O^(z) and Ny."""
    seen = []
    real = cycles_mod.break_cycles

    def spy(rec, Oz, ny):
        seen.append((rec.copy(), Oz, ny))
        return real(rec, Oz, ny)

    mp = pytest.MonkeyPatch()
    mp.setattr("textile_dsl.generator.pipeline.break_cycles", spy)
    try:
        generate(compile_topology(load(request.param), cells=(2, 1)), rng=3)
    finally:
        mp.undo()
    ((rec, Oz, ny),) = seen
    return rec, Oz, ny


@pytest.mark.parametrize("in_place", [True, False])
@pytest.mark.parametrize("cyclic", [False, True])
def test_break_cycles_keeps_the_other_records_in_place(records, cyclic, in_place, monkeypatch):
    monkeypatch.setattr(disc, "COMPACT_MAX", 10**9 if in_place else 0)
    rec0, Oz, ny = records
    Oz = Oz.copy()
    if cyclic:  # the first three tows of a point of three or more made cyclic: a few removals
        key = rec0.i.astype(np.int64) * ny + rec0.j
        pts, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        if not (cnt >= 3).any():
            pytest.skip("no grid point holds three tows")
        at = inv == np.flatnonzero(cnt >= 3)[0]
        a, b, c = rec0.tow[at][:3]
        thick = bool(((rec0.zhi - rec0.zlo)[at][:3] > Z_TOL).all())
        Oz[a, b], Oz[b, c], Oz[c, a] = 1, 1, 1
        Oz[b, a], Oz[c, b], Oz[a, c] = -1, -1, -1
    rec = rec0.copy()
    buffers = [rec.tow, rec.i, rec.j, rec.zlo, rec.zhi]
    out, info = cycles_mod.break_cycles(rec, Oz, ny)
    if cyclic and thick:  # that point's cycle has members of positive length: it is found
        assert info["cycle_points"] >= 1
    assert out is rec  # consumed: the caller's object holds the kept records, no second set
    for a, b in zip(buffers, [out.tow, out.i, out.j, out.zlo, out.zhi], strict=True):
        assert np.shares_memory(a, b) == (in_place or info["cycle_records_removed"] == 0)
    # the kept records are the input's, in the input's order, less the removed ones
    npg = int(rec0.i.max() + 1) * ny
    k0 = rec0.tow.astype(np.int64) * npg + rec0.i.astype(np.int64) * ny + rec0.j
    k1 = out.tow.astype(np.int64) * npg + out.i.astype(np.int64) * ny + out.j
    keep = np.isin(k0, k1)
    assert len(k0) - keep.sum() == info["cycle_records_removed"]
    np.testing.assert_array_equal(k0[keep], k1)
    if info["cycle_points"] == 0:  # nothing to break: the intervals are untouched
        np.testing.assert_array_equal(out.zlo, rec0.zlo)
        np.testing.assert_array_equal(out.zhi, rec0.zhi)
    else:  # sections that kept all their records are only re-expressed about their mid-points
        same = np.repeat(out.sec_count == rec0.sec_count, out.sec_count)
        np.testing.assert_allclose(out.zlo[same], rec0.zlo[keep][same], rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.zhi[same], rec0.zhi[keep][same], rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_the_grouping_of_the_remaining_records_is_derived_without_a_sort(seed):
    from textile_dsl.generator.zorder import drop_from_groups, group_points

    rng = np.random.default_rng(seed)
    R = int(rng.integers(1, 3000))
    key = rng.integers(0, max(1, R // int(rng.integers(1, 6))), R).astype(np.int64)
    m = int(rng.integers(0, R))  # up to all but one record
    drop = np.unique(rng.choice(R, m, replace=False)) if m else np.zeros(0, np.int64)
    keep = np.ones(R, bool)
    keep[drop] = False
    got = drop_from_groups(group_points(key), drop)
    want = group_points(key[keep])
    for a, b in zip(got, want):
        assert a.dtype == b.dtype and np.array_equal(a, b)
