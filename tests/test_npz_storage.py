"""specimen.npz storage (issue 13): stored by default, deflate on request, the same arrays either way."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from textile_dsl._util import bundled_names
from textile_dsl.cli import main
from textile_dsl.errors import OptionError
from textile_dsl.formats.npz import load_arrays, save_specimen, specimen_arrays
from textile_dsl.formats.registry import writer_options


@pytest.fixture(scope="module")
def unit_cell():
    from textile_dsl.api import load
    from textile_dsl.generator import generate
    from textile_dsl.topology.compiler import compile_topology

    return generate(compile_topology(load("plain_weave")), rng=3)


def _compress_types(path):
    with zipfile.ZipFile(path) as z:
        return {i.compress_type for i in z.infolist()}


@pytest.mark.parametrize(
    ("compress", "kind"),
    [
        ("none", zipfile.ZIP_STORED),
        (False, zipfile.ZIP_STORED),
        ("deflate", zipfile.ZIP_DEFLATED),
        (True, zipfile.ZIP_DEFLATED),
    ],
)
def test_each_choice_gives_the_same_arrays_to_plain_numpy_load(unit_cell, tmp_path, compress, kind):
    path = tmp_path / "s.npz"
    save_specimen(path, unit_cell, compress=compress)
    assert _compress_types(path) == {kind}
    want = specimen_arrays(unit_cell)
    with np.load(path) as got:
        assert sorted(got.files) == sorted(want)
        for k, v in want.items():
            assert got[k].dtype == np.asarray(v).dtype and np.array_equal(got[k], v), k


@pytest.mark.parametrize("name", bundled_names())
def test_the_stored_file_is_numpy_savez_byte_for_byte(name, tmp_path):
    """The stored writer hands numpy's zip entries the arrays' own memory: the same bytes as
    ``numpy.savez`` of the same arrays, trial tows and periodic flag included."""
    import io

    from textile_dsl.api import load
    from textile_dsl.generator import generate
    from textile_dsl.topology.compiler import compile_topology

    topo = compile_topology(load(name))
    for kw in ({}, {"keep_trial": True, "periodic": True}):
        spec = generate(topo, rng=5, grid=(40, 30), **kw)
        ref = io.BytesIO()
        np.savez(ref, **specimen_arrays(spec))
        save_specimen(tmp_path / "s.npz", spec)
        assert (tmp_path / "s.npz").read_bytes() == ref.getvalue()


def test_the_default_is_stored_and_deflate_is_smaller(unit_cell, tmp_path):
    save_specimen(tmp_path / "a.npz", unit_cell)
    save_specimen(tmp_path / "b.npz", unit_cell, compress="deflate")
    assert _compress_types(tmp_path / "a.npz") == {zipfile.ZIP_STORED}
    assert (tmp_path / "b.npz").stat().st_size < (tmp_path / "a.npz").stat().st_size
    a, b = load_arrays(tmp_path / "a.npz"), load_arrays(tmp_path / "b.npz")
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_an_unknown_codec_is_an_option_error(unit_cell, tmp_path):
    with pytest.raises(OptionError, match="compress must be one of none, deflate"):
        save_specimen(tmp_path / "s.npz", unit_cell, compress="lz4")
    assert not (tmp_path / "s.npz").exists()


def test_the_cli_routes_compress_to_the_npz_writer(tmp_path, capsys):
    assert "compress" in writer_options(".npz")
    out = tmp_path / "s.npz"
    assert main(["generate", "plain_weave", "--seed", "3", "-o", str(out), "-O", "compress=deflate"]) == 0
    assert _compress_types(out) == {zipfile.ZIP_DEFLATED}
    assert main(["generate", "plain_weave", "--seed", "3", "-o", str(out), "-O", "compress=xz"]) == 2
    assert "compress must be one of" in capsys.readouterr().err
