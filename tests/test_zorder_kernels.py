"""The z-ordering's vectorised kernels against plain references (issue 13: faster, same results)."""

from __future__ import annotations

import numpy as np
import pytest

from textile_dsl._util import bundled_names
from textile_dsl.api import load
from textile_dsl.generator import generate
from textile_dsl.generator.zorder import group_points, pair_errors, point_errors, row_order, size_classes
from textile_dsl.geometry import Z_TOL
from textile_dsl.topology.compiler import compile_topology


def _pair_errors_loops(lo, hi, O):
    """Eq. (6) errors pair by pair, with Python loops (the reference)."""
    P, k = lo.shape
    E = np.zeros((P, k, k), bool)
    for p in range(P):
        for a in range(k):
            for b in range(k):
                if a == b:
                    continue
                a_below = lo[p, a] < hi[p, b] - Z_TOL
                b_below = lo[p, b] < hi[p, a] - Z_TOL
                E[p, a, b] = (
                    (a_below and b_below) or (O[p, a, b] == 1 and a_below) or (O[p, b, a] == 1 and b_below)
                )
    return E


def _random_points(rng, P, k, nt=8):
    """Intervals on a coarse lattice (many ties, touching and zero-length records), tows, O^(z)."""
    lo = rng.integers(0, 3 * k, (P, k)) * 0.25
    hi = lo + rng.integers(0, 4, (P, k)) * 0.25  # zero-length records included
    T = np.array([rng.permutation(nt)[:k] for _ in range(P)])
    Oz = rng.integers(-1, 2, (nt, nt)).astype(np.int8)  # not antisymmetric: both entries are read
    np.fill_diagonal(Oz, 0)
    return lo, hi, T, Oz


@pytest.mark.parametrize("k", [2, 3, 4, 6])
def test_pair_and_point_errors_match_the_pairwise_definition(k):
    rng = np.random.default_rng(k)
    lo, hi, T, Oz = _random_points(rng, 300, k)
    O = Oz[T[:, :, None], T[:, None, :]]
    E = pair_errors(lo, hi, O)
    ref = _pair_errors_loops(lo, hi, O)
    np.testing.assert_array_equal(E, ref)
    assert 0 < ref.any(axis=(1, 2)).sum() < len(lo)  # both kinds of points are exercised
    bad = point_errors(np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T), np.ascontiguousarray(T.T), Oz)
    np.testing.assert_array_equal(bad, ref.any(axis=(1, 2)))


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_row_order_is_the_lexsort_of_each_point(k):
    rng = np.random.default_rng(10 + k)
    P = 400
    key = rng.integers(0, 3, (k, P))  # many equal keys
    z = rng.integers(0, 3, (k, P)) * 0.5  # many equal z
    o = row_order(key, z)
    point = np.repeat(np.arange(P), k)
    np.testing.assert_array_equal(o, np.lexsort((z.T.ravel(), key.T.ravel(), point)))
    np.testing.assert_array_equal(o // k, point)  # a permutation within each point
    # a NaN takes numpy's own order (NaN last)
    z[0, 0] = np.nan
    np.testing.assert_array_equal(row_order(key, z), np.lexsort((z.T.ravel(), key.T.ravel(), point)))


def test_size_classes_sorts_each_point_stably_and_covers_the_groups():
    rng = np.random.default_rng(3)
    key = rng.integers(0, 500, 3000)
    zkey = rng.integers(0, 4, 3000) * 0.1  # ties: their order must be that of the grouping
    order, starts, sizes = group_points(key)
    seen = []
    ks = []
    for k, I in size_classes(order, starts, sizes, zkey):
        ks.append(k)
        assert I.shape[1] == k
        first = order[starts[sizes == k][:, None] + np.arange(k)]
        ref = np.take_along_axis(first, np.argsort(zkey[first], axis=1, kind="stable"), axis=1)
        np.testing.assert_array_equal(I, ref)
        assert np.all(key[I] == key[I[:, :1]])  # one grid point per row
        seen.append(I.ravel())
    assert ks == sorted(ks) and min(ks) >= 2
    np.testing.assert_array_equal(np.sort(np.concatenate(seen)), np.flatnonzero(np.bincount(key)[key] >= 2))
    assert [k for k, _ in size_classes(order, starts, sizes, kmin=3)] == [k for k in ks if k >= 3]
    assert list(size_classes(order[:0], starts[:0], sizes[:0])) == []


@pytest.mark.parametrize("name", bundled_names())
def test_the_screen_finds_exactly_the_points_in_error_on_every_architecture(name, monkeypatch):
    # the records the z-ordering receives, screened class by class against the pairwise reference
    import textile_dsl.generator.section_shift as pipeline  # step 4 calls zorder from there

    real = pipeline.zorder
    checked = []

    def spy(zlo, zhi, tow, key, Oz, genus, *, groups=None, copy=True, anchor=None):
        order, starts, sizes = groups
        for _k, I in size_classes(order, starts, sizes, 0.5 * (zlo + zhi)):
            T = tow[I]
            O = Oz[T[:, :, None], T[:, None, :]]
            ref = _pair_errors_loops(zlo[I], zhi[I], O)
            np.testing.assert_array_equal(pair_errors(zlo[I], zhi[I], O), ref)
            bad = point_errors(zlo[I.T], zhi[I.T], T.T, Oz)
            np.testing.assert_array_equal(bad, ref.any(axis=(1, 2)))
            checked.append(len(I))
        return real(zlo, zhi, tow, key, Oz, genus, groups=groups, copy=copy, anchor=anchor)

    monkeypatch.setattr(pipeline, "zorder", spy)
    spec = generate(compile_topology(load(name)), rng=7)
    assert sum(checked) > 0  # every architecture has points shared by two tows or more
    assert spec.stats.order_errors == 0


class _LazyOz:
    """An O^(z) that answers only ``[m, n]`` lookups, like the compiler's OrderingRules."""

    def __init__(self, a):
        self.a = a

    def __getitem__(self, key):
        m, n = key
        return self.a[np.asarray(m), np.asarray(n)]


@pytest.mark.parametrize("name", ["angle_interlock", "triaxial_braid"])
def test_zorder_gives_the_same_with_a_lazy_oz_and_leaves_its_inputs_alone(name, monkeypatch):
    import textile_dsl.generator.section_shift as pipeline  # step 4 calls zorder from there

    real = pipeline.zorder
    seen = []

    def spy(zlo, zhi, tow, key, Oz, genus, *, groups=None, copy=True, anchor=None):
        lo0, hi0 = zlo.copy(), zhi.copy()
        a = real(zlo, zhi, tow, key, Oz, genus, groups=groups, copy=True, anchor=anchor)
        np.testing.assert_array_equal(zlo, lo0)  # copy=True: the inputs are not touched
        np.testing.assert_array_equal(zhi, hi0)
        lazy = _LazyOz(np.asarray(Oz))
        b = real(zlo.copy(), zhi.copy(), tow, key, lazy, genus, groups=groups, copy=False, anchor=anchor)
        seen.append((a, b))
        return real(zlo, zhi, tow, key, Oz, genus, groups=groups, copy=copy, anchor=anchor)

    monkeypatch.setattr(pipeline, "zorder", spy)
    generate(compile_topology(load(name)), rng=7)
    assert len(seen) == 2  # the centre-of-mass pass and the anchored pass (section_shift)
    for a, b in seen:
        assert a[2]["zorder_points"] > 0 and a[2] == b[2]
        assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
