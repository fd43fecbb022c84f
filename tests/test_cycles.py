"""The O^(z) cycle test (textile_dsl.topology.cycles.on_cycle), shared by the topology checker
(rule "stacking") and the generator (cycle breaking before z-ordering), against networkx."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from textile_dsl.topology.cycles import on_cycle


def _random_orderings(rng, P, k, density):
    """P random antisymmetric O^(z) tables over k tows (entries -1, 0, 1), as the arrays are."""
    O = np.zeros((P, k, k), np.int8)
    iu = np.triu_indices(k, 1)
    vals = rng.choice([-1, 0, 1], size=(P, len(iu[0])), p=[density / 2, 1 - density, density / 2])
    O[:, iu[0], iu[1]] = vals
    return O - O.transpose(0, 2, 1)


@pytest.mark.parametrize("k", [2, 3, 4, 5, 7, 10])
def test_members_on_a_cycle_are_the_nodes_of_nontrivial_strong_components(k):
    rng = np.random.default_rng(k)
    O = _random_orderings(rng, 300, k, 0.8)
    got = on_cycle(O == 1)
    for p in range(len(O)):
        G = nx.DiGraph()
        G.add_nodes_from(range(k))
        G.add_edges_from(zip(*np.nonzero(O[p] == 1)))
        want = np.zeros(k, bool)
        for comp in nx.strongly_connected_components(G):
            if len(comp) > 1:
                want[list(comp)] = True
        np.testing.assert_array_equal(got[p], want)
        # the checker's question (can the set be stacked?) is the row's any()
        assert bool(got[p].any()) == (not nx.is_directed_acyclic_graph(G))


def test_a_three_cycle_and_a_chain():
    above = np.zeros((2, 3, 3), bool)
    above[0, 0, 1] = above[0, 1, 2] = above[0, 2, 0] = True  # 0 over 1 over 2 over 0
    above[1, 0, 1] = above[1, 1, 2] = above[1, 0, 2] = True  # a tower
    assert on_cycle(above).tolist() == [[True, True, True], [False, False, False]]


# ------------------------------------------------------------------ cyclic_sets (issue 13)


def _exhaustive(T, Oz):
    """The old way: one (P, k, k) "above" matrix per row and its closure."""
    return on_cycle(Oz[T[:, :, None], T[:, None, :]] == 1).any(axis=1)


@pytest.mark.parametrize("k", [2, 3, 4, 5, 6, 9, 10])
@pytest.mark.parametrize("n_tows", [12, 40, 400])
def test_cyclic_sets_flags_exactly_the_rows_the_exhaustive_test_flags(k, n_tows):
    from textile_dsl.topology.cycles import cyclic_sets

    rng = np.random.default_rng(100 * k + n_tows)
    seen = []
    for density in (0.1, 0.6, 1.0):
        O = np.zeros((n_tows, n_tows), np.int8)
        iu = np.triu_indices(n_tows, 1)
        O[iu] = rng.choice([-1, 0, 1], size=len(iu[0]), p=[density / 2, 1 - density, density / 2])
        O = O - O.T
        # distinct tows per row, few distinct sets (as at real grid points), rows in any order
        base = np.array([rng.choice(n_tows, k, replace=False) for _ in range(40)])
        T = base[rng.integers(0, len(base), 600)]
        T = np.take_along_axis(T, rng.permuted(np.tile(np.arange(k), (len(T), 1)), axis=1), axis=1)
        got = cyclic_sets(T.astype(np.int32), O, n_tows)
        np.testing.assert_array_equal(got, _exhaustive(T, O))
        seen.append(got)
    if k >= 3:  # the test is not vacuous: both kinds of rows occur
        assert np.concatenate(seen).any() and not np.concatenate(seen).all()


def test_cyclic_sets_finds_a_three_cycle_and_a_four_cycle_without_cyclic_triples():
    from textile_dsl.topology.cycles import cyclic_sets

    n = 6
    O = np.zeros((n, n), np.int8)

    def over(a, b):
        O[a, b], O[b, a] = 1, -1

    over(0, 1), over(1, 2), over(2, 0)  # a 3-cycle 0 > 1 > 2 > 0
    over(2, 3), over(3, 4), over(4, 5), over(5, 2)  # a 4-cycle 2 > 3 > 4 > 5 > 2; 2-4 and 3-5 unordered
    rows = np.array(
        [[0, 1, 2, 3], [3, 4, 5, 2], [2, 3, 4, 0], [5, 3, 4, 1], [1, 0, 2, 5], [4, 2, 5, 3], [3, 4, 5, 0]]
    )
    want = [True, True, False, False, True, True, False]
    assert cyclic_sets(rows, O, n).tolist() == want == _exhaustive(rows, O).tolist()
    # no triple of the 4-cycle is cyclic: a test of triples alone would miss it
    tri = np.array([[2, 3, 4], [3, 4, 5], [4, 5, 2], [5, 2, 3]])
    assert not cyclic_sets(tri, O, n).any()
    # the lazy ordering arrays of the compiler are indexed the same way
    assert cyclic_sets(rows, _Lookup(O), n).tolist() == want


class _Lookup:
    """Something indexed ``[m, n]`` with integer arrays, as the compiler's OrderingRules."""

    def __init__(self, O):
        self._O = O
        self.shape = O.shape

    def __getitem__(self, key):
        return self._O[key]


def test_unique_rows_is_numpys_unique_of_rows_in_both_paths():
    from textile_dsl.topology.cycles import unique_rows

    rng = np.random.default_rng(3)
    for base, c in [(5, 3), (160, 4), (2**40, 3)]:  # the last does not fit one int64 code
        rows = rng.integers(0, min(base, 9), (500, c))
        rows = np.repeat(rows, rng.integers(1, 6, len(rows)), axis=0)  # runs of equal rows, as at grid points
        sets, inv = unique_rows(rows, base)
        want, winv = np.unique(rows, axis=0, return_inverse=True)
        np.testing.assert_array_equal(sets, want)
        np.testing.assert_array_equal(inv, winv.reshape(-1))
        np.testing.assert_array_equal(sets[inv], rows)
