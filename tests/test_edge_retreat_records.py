"""Edge retreat touches only the retreated sections' records (issue 13: the others are re-centred in one pass)."""

from __future__ import annotations

import numpy as np
import pytest

from textile_dsl._util import bundled_names
from textile_dsl.api import load
from textile_dsl.generator import generate
from textile_dsl.topology.compiler import compile_topology


@pytest.mark.parametrize("name", bundled_names())
def test_sections_not_retreated_keep_their_records_and_retreated_ones_their_area(name, monkeypatch):
    import textile_dsl.generator.pipeline as pipeline

    real = pipeline.edge_retreat
    seen = []

    def spy(rec, genus, Orho, wrap=None):
        before = rec.copy()
        out, abut, info = real(rec, genus, Orho, wrap=wrap)
        seen.append((before, out.copy(), abut, info))  # the later steps correct the records in place
        return out, abut, info

    monkeypatch.setattr(pipeline, "edge_retreat", spy)
    topo = compile_topology(load(name), cells=(2, 2))
    generate(topo, rng=3)
    ((before, out, abut, info),) = seen
    # the sections of a retreated pair: those of the abutments' tows on the abutments' rows
    axis = np.zeros(topo.n_tows, np.int64)
    axis[before.sec_tow] = before.sec_axis
    big = 1 << 32
    keys = [
        t.astype(np.int64) * big + np.where(axis[t] == 0, abut[:, 2], abut[:, 3])
        for t in (abut[:, 0], abut[:, 1])
    ]
    cut = np.isin(before.sec_tow.astype(np.int64) * big + before.sec_row, np.concatenate(keys))
    same = ~cut
    np.testing.assert_array_equal(out.sec_col0[same], before.sec_col0[same])
    np.testing.assert_array_equal(out.sec_count[same], before.sec_count[same])
    s0, s1 = before.sec_start, out.sec_start
    rb, ro = before.rec_sec, out.rec_sec
    # records of sections whose extent is unchanged: same tow, point and interval (up to the rounding
    # of re-centring, mid -+ length / 2)
    kb, ko = same[rb], same[ro]
    np.testing.assert_array_equal(out.tow[ko], before.tow[kb])
    np.testing.assert_array_equal(out.i[ko], before.i[kb])
    np.testing.assert_array_equal(out.j[ko], before.j[kb])
    np.testing.assert_allclose(out.zlo[ko], before.zlo[kb], rtol=0, atol=1e-14)
    np.testing.assert_allclose(out.zhi[ko], before.zhi[kb], rtol=0, atol=1e-14)
    # the records are still grouped by section, in the new extents, without holes
    assert len(out.tow) == int(out.sec_count.sum())
    col = out.col()
    np.testing.assert_array_equal(col - out.sec_col0[ro], np.arange(len(col)) - s1[ro])
    # sections that were cut get their target area back (where the dilation could act)
    cut &= out.sec_count > 0
    if info["edge_retreat_area_unrestored"] == 0 and cut.any():
        np.testing.assert_allclose(out.section_area()[cut], out.sec_area[cut], rtol=1e-9)
    assert len(s0) == len(s1)
    assert cut.any() == (info["edge_retreat_rows"] > 0)
