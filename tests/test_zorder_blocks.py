"""Step 4 in blocks (issue 13): the same bytes whatever the block sizes, the sort without a sort."""

from __future__ import annotations

import numpy as np
import pytest

import textile_dsl.generator.section_shift as section_shift
import textile_dsl.generator.zorder as zorder_mod
from textile_dsl._util import bundled_names
from textile_dsl.api import load
from textile_dsl.generator import generate
from textile_dsl.generator.zorder import group_points, size_classes, zorder
from textile_dsl.topology.compiler import compile_topology


@pytest.mark.parametrize("name", bundled_names())
def test_step_4_gives_the_same_bytes_in_blocks_of_any_size(name, monkeypatch):
    # blocks of 3 points and of a few sections: every running sum and every section sum is
    # carried across many block boundaries, and the rounds of a class are split between blocks
    topo = compile_topology(load(name))
    ref = generate(topo, rng=7)
    monkeypatch.setattr(zorder_mod, "BLOCK_POINTS", 3)
    monkeypatch.setattr(section_shift, "BLOCK_RECORDS", 40)
    small = generate(topo, rng=7)
    if name in ("angle_interlock", "angle_interlock_calibrated"):  # dense: re-stacked over rounds
        assert ref.stats.zorder_points > 100 and ref.stats.zorder_rounds >= 2
    for f in ("tow", "i", "j", "zlo", "zhi"):
        assert getattr(ref.occ, f).tobytes() == getattr(small.occ, f).tobytes()
    assert ref.stats.zorder_records_moved == small.stats.zorder_records_moved
    assert ref.stats.zorder_rounds == small.stats.zorder_rounds
    assert ref.stats.zorder_sections_shifted == small.stats.zorder_sections_shifted


@pytest.mark.parametrize("k", [3, 4, 6])
def test_the_rank_sort_is_the_stable_argsort_of_each_point(k):
    rng = np.random.default_rng(20 + k)
    P = 500
    z = rng.integers(0, 3, (k, P)) * 0.5  # many ties: they keep the order of the rows
    z[0, :50] = -0.0  # -0 and +0 are a tie too
    z[1, :50] = 0.0
    dst = zorder_mod._sort_positions(z)
    srt = np.argsort(z, axis=0, kind="stable")  # srt[r, p]: the row sorted r-th
    ref = np.empty((k, P), np.intp)
    ref[srt, np.arange(P)] = np.arange(k)[:, None] * P + np.arange(P)
    np.testing.assert_array_equal(dst, ref)
    z[2, 7] = np.nan
    assert zorder_mod._sort_positions(z) is None  # NaN: numpy's own sort (NaN last) instead


def test_size_classes_with_a_nan_key_sorts_it_last():
    key = np.repeat(np.arange(40), 4)
    zkey = np.tile([0.3, np.nan, 0.1, 0.2], 40)
    order, starts, sizes = group_points(key)
    ((k, I),) = list(size_classes(order, starts, sizes, zkey))
    assert k == 4
    np.testing.assert_array_equal(zkey[I[0]][:3], [0.1, 0.2, 0.3])
    assert np.isnan(zkey[I[:, 3]]).all()


def test_zorder_with_per_section_priorities_is_that_with_per_record_ones():
    rng = np.random.default_rng(5)
    nt, P, k = 6, 400, 4
    Oz = np.zeros((nt, nt), np.int8)
    Oz[np.triu_indices(nt, 1)] = 1
    Oz -= Oz.T  # tow m above tow n for m < n
    genus = np.arange(nt) % 3
    tow = np.concatenate([rng.permutation(nt)[:k] for _ in range(P)])
    key = np.repeat(np.arange(P), k)
    lo = rng.integers(0, 8, P * k) * 0.25
    hi = lo + rng.integers(0, 4, P * k) * 0.25
    sec = rng.integers(0, 30, P * k)  # a section index per record
    sec_prio = rng.integers(1, 4, 30) * 0.1
    a = zorder(lo, hi, tow, key, Oz, genus, anchor=sec_prio[sec])
    b = zorder(lo, hi, tow, key, Oz, genus, anchor=(sec_prio, sec))
    assert a[2]["zorder_points"] > 0 and a[2] == b[2]
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()


@pytest.mark.parametrize("block", [1, 2, 7, 1 << 18])
def test_group_points_in_blocks_finds_every_group(block, monkeypatch):
    monkeypatch.setattr(zorder_mod, "_GROUP_BLOCK", block)
    rng = np.random.default_rng(block)
    for R in (0, 1, 2, 30, 1001):
        key = rng.integers(0, max(R // 3, 1), R)
        order, starts, sizes = group_points(key)
        assert order.dtype == starts.dtype == sizes.dtype == np.int32
        np.testing.assert_array_equal(np.sort(order), np.arange(R))  # a permutation
        ks = key[order]
        assert np.all(ks[1:] >= ks[:-1])
        np.testing.assert_array_equal(ks[starts], np.unique(key))  # one group per distinct key
        np.testing.assert_array_equal(sizes, np.bincount(key)[np.unique(key)] if R else [])
