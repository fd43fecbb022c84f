"""The paper's plain weave and triaxial braid, rewritten in the new style (issue 10): ``let``,
templates (``like``), ``pattern plain`` and derived z paths (``path plateau``).  Their first
versions, which wrote their z paths by hand, are kept as test data (``tests/data/legacy/``); both
texts must compile to the same topology."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import textile_dsl
from textile_dsl._util import resource_dir
from textile_dsl.geometry import ellipse_height, ellipse_width
from textile_dsl.language.parser import parse_architecture
from textile_dsl.topology.check import DEFAULT_RULES

LEGACY = Path(__file__).parent / "data" / "legacy"
REWRITTEN = ("plain_weave", "triaxial_braid")


def _pair(name: str):
    return textile_dsl.load(name), parse_architecture(LEGACY / f"{name}.tex")


@pytest.mark.parametrize("name", REWRITTEN)
def test_the_rewrite_is_the_first_version_written_shorter(name):
    new = (resource_dir("architectures") / f"{name}.tex").read_text()
    old = (LEGACY / f"{name}.tex").read_text()

    def code(t: str) -> list[str]:
        return [ln for ln in t.splitlines() if ln.split("#")[0].strip()]

    assert len(code(new)) < len(code(old))
    assert "let " in new and " like " in new and "pattern plain" in new
    assert all(len(ln) <= 100 for ln in new.splitlines())


@pytest.mark.parametrize("name", REWRITTEN)
@pytest.mark.parametrize("cells", [(1, 1), (2, 3)])
def test_both_texts_give_the_same_topology(name, cells):
    new, old = _pair(name)
    a = textile_dsl.compile(new, cells=cells).to_arrays()
    b = textile_dsl.compile(old, cells=cells).to_arrays()
    assert set(a) == set(b)
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


def test_the_plain_weave_derives_its_z_paths_without_warnings():
    """No hand-computed z breakpoint: the bundled plain weave derives them, and check is silent."""
    text = (resource_dir("architectures") / "plain_weave.tex").read_text()
    code = "\n".join(ln.split("#")[0] for ln in text.splitlines())
    assert "profile z" not in code and code.count("path plateau") == 1
    topo = textile_dsl.compile(textile_dsl.load("plain_weave"))
    report = textile_dsl.check(topo, rules=[*DEFAULT_RULES, "sections"])
    assert report.ok and not report.warnings, report.format()
    # the derived path: flat at +-(h/2 + clearance/2) across the crossing weft (1.236 mm wide,
    # centred on s = 1 and s = 3), so warp and weft sections clear by the 0.006 mm clearance
    w, h = float(ellipse_width(0.12, 10)), float(ellipse_height(0.12, 10))
    level = 0.5 * h + 0.003
    z = textile_dsl.load("plain_weave").genus("warp").profile("z")
    expected = [(1 - w / 2, level), (1 + w / 2, level), (3 - w / 2, -level), (3 + w / 2, -level)]
    assert np.allclose(z.points, expected, atol=1e-12)


def test_the_triaxial_braid_derives_its_z_paths_without_warnings():
    """No hand-computed z breakpoint: the bias tows derive theirs across the +-60 deg crossings
    (triple points included), and the nominal sections keep the stated clearance everywhere."""
    text = (resource_dir("architectures") / "triaxial_braid.tex").read_text()
    code = "\n".join(ln.split("#")[0] for ln in text.splitlines())
    assert "profile z" not in code and code.count("path plateau clearance 0.015 mm") == 1
    arch = textile_dsl.load("triaxial_braid")
    topo = textile_dsl.compile(arch, cells=(2, 2))
    report = textile_dsl.check(topo, rules=[*DEFAULT_RULES, "sections"], grid_spacing=0.02)
    assert report.ok and not report.warnings, report.format()
    # levels: over the axial tow's top by the clearance at the triple points, h/2 + c/2 from the
    # mid-plane at the crossovers between the axial tows; held across the sheared footprint
    w, h = float(ellipse_width(0.1131, 10)), float(ellipse_height(0.1131, 10))
    z = arch.genus("plus").profile("z")
    levels = sorted({round(v, 12) for _, v in z.points})
    assert levels == pytest.approx([-(0.5 * h + 0.0075), h + 0.015], abs=1e-9)
    sin, cot = np.sin(np.radians(60)), 1 / np.tan(np.radians(60))
    footprint = w / (2 * sin) + 0.5 * w * cot
    top = [s for s, v in z.points if v == max(v for _, v in z.points)]
    assert top[1] - top[0] == pytest.approx(2 * footprint, abs=1e-9)
    # the first version's written plateaus (+-0.85 mm) were shorter than the footprint
    old = parse_architecture(LEGACY / "triaxial_braid.tex").genus("plus").profile("z")
    assert [s for s, _ in old.points][:2] == [0.0, 0.85] and 0.85 < footprint
