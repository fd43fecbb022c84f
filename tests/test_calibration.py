"""Calibration: the iteration converges on a known response, fails loudly when it cannot, and the
calibrated .tex keeps everything but the stochastic numbers."""

import types
from pathlib import Path

import numpy as np
import pytest

import textile_dsl.stats.collation as collation_mod
import textile_dsl.stats.ensemble as ensemble_mod
from textile_dsl.api import loads
from textile_dsl.errors import OptionError
from textile_dsl.stats.calibration import (
    before_after_table,
    calibrate,
    rewrite_stochastic,
    targets_of,
    with_inputs,
)

SOURCE = """\
# header comment: stochastic z sigma 9 zeta 9 must stay
textile demo {
  units mm deg
  cell 4.0 mm x 4.0 mm
  thickness 0.30 mm
  genus warp {
    direction x
    tows 2 spacing 2.0 mm offset 1.0 mm
    period 4.0 mm phase 0 mm shift 2.0 mm
    section area 0.12 mm2 aspect 10 angle 0 deg
    profile z [1.0: 0.07, 3.0: -0.07]
    stochastic xi sigma 20 um zeta 3.0       # um on purpose
    stochastic z zeta 3.0 mm sigma 0.01
    stochastic area sigma 0.005 mm2 zeta 3.0
  }
  genus weft {
    direction y
    tows 2 spacing 2.0 mm offset 1.0 mm
    period 4.0 mm phase 0 mm shift 2.0 mm
    section area 0.12 mm2 aspect 10 angle 0 deg
    profile z [1.0: -0.07, 3.0: 0.07]
    stochastic xi sigma 0.02 zeta 3.0; stochastic z sigma 0.01 zeta 3.0
  }
  crossings warp/weft pattern plain
}
"""


def test_rewrite_keeps_everything_else():
    arch = loads(SOURCE, filename="demo.tex")
    assert targets_of(arch, ("xi", "z"))[("warp", "xi")] == pytest.approx((0.02, 3.0))
    vals = {("warp", "xi"): (0.0234567, 2.5), ("warp", "z"): (0.0123, 4.25), ("weft", "z"): (0.011, 1.75)}
    new = rewrite_stochastic(SOURCE, vals)
    again = loads(new, filename="new.tex")
    for (g, v), (s, z) in vals.items():
        st = again.genus(g).stochastic[v]
        assert st.sigma == pytest.approx(float(f"{s:.5g}")) and st.zeta == pytest.approx(z)
    # untouched statements and comments are byte-identical
    assert again.genus("weft").stochastic["xi"].sigma == pytest.approx(0.02)
    assert again.genus("warp").stochastic["area"].sigma == pytest.approx(0.005)
    assert new.splitlines()[0] == SOURCE.splitlines()[0]
    assert "# um on purpose" in new
    changed = [i for i, (a, b) in enumerate(zip(SOURCE.splitlines(), new.splitlines())) if a != b]
    assert changed == [11, 12, 21]
    with pytest.raises(OptionError):
        rewrite_stochastic(SOURCE, {("warp", "angle"): (1.0, 1.0)})


def _fake_pipeline(monkeypatch, response):
    """Replace the ensemble by an analytic response outputs = response(inputs) (deterministic)."""
    calls = []

    def fake_run(topo, n, **kw):
        calls.append(kw["seed"])
        return types.SimpleNamespace(stats=topo, elapsed=0.0)

    def fake_collate(topo, _topo, **kw):
        genera = {}
        for g in topo.architecture.genera:
            sig, zet = {}, {}
            for v, st in g.stochastic.items():
                sig[v], zet[v] = response(g.name, v, st.generator_sigma, st.generator_zeta)
            genera[g.name] = types.SimpleNamespace(sigma=sig, zeta=zet)
        return types.SimpleNamespace(genera=genera)

    monkeypatch.setattr(ensemble_mod, "run_ensemble", fake_run)
    monkeypatch.setattr(collation_mod, "collate", fake_collate)
    return calls


def test_calibration_converges_on_nonlinear_response(monkeypatch):
    # sigma 15 % low and zeta ~1.7x long and nonlinear, like the paper's Table 4
    calls = _fake_pipeline(monkeypatch, lambda g, v, s, z: (0.85 * s, 1.2 * z**1.3))
    arch = loads(SOURCE, filename="demo.tex")
    res = calibrate(arch, n=3, seed=5, max_iter=8)
    assert res.converged, res.message
    assert len(res.history) <= 6
    assert set(calls) == {5}  # common random numbers: same seed every iteration
    for k, (ts, tz) in res.targets.items():
        os_, oz = res.outputs[k]
        assert abs(os_ / ts - 1) <= 0.02 and abs(oz / tz - 1) <= 0.05
        assert res.inputs[k][0] == pytest.approx(ts / 0.85, rel=0.03)
    cal = loads(res.tex, filename="cal.tex")
    z = cal.genus("warp").stochastic["z"]  # the inputs are written beside the targets
    assert z.input_sigma == pytest.approx(res.inputs[("warp", "z")][0], rel=1e-4)
    assert z.input_zeta == pytest.approx(res.inputs[("warp", "z")][1], rel=1e-4)
    assert (z.sigma, z.zeta) == (0.01, 3.0)  # the targets stay
    assert cal.genus("warp").sigma("z") == z.input_sigma  # and the generator draws with the input
    assert cal.genus("warp").stochastic["area"].input_sigma is None  # not calibrated
    assert len(res.tex.splitlines()) == len(SOURCE.splitlines())  # inputs on the lines of their targets
    assert res.tex.count("input") == 2 * len(res.targets)
    # calibrating the calibrated file starts from its inputs: converged at once
    again = calibrate(cal, n=3, seed=5, max_iter=8)
    assert again.converged and len(again.history) == 1
    table = before_after_table(res)
    assert table.count("\n") == 2 + len(res.targets)


def test_calibration_stops_with_clear_message(monkeypatch):
    # sigma output saturates at 0.012: the weft z target 0.01 is fine but 0.02 (xi) is unreachable
    _fake_pipeline(monkeypatch, lambda g, v, s, z: (min(s, 0.012), z))
    arch = loads(SOURCE, filename="demo.tex")
    res = calibrate(arch, n=2, max_iter=4)
    assert not res.converged
    assert "not converged after" in res.message and len(res.history) <= 4
    assert "warp.xi" in res.message and "warp.z" not in res.message
    # the saturated sigma is recognised as one that does not follow its input, and held
    assert "warp.xi sigma" in res.message and "did not follow their inputs" in res.message
    assert res.inputs[("weft", "z")][0] == pytest.approx(0.01, rel=0.03)  # the others converged


def test_undefined_output_stops(monkeypatch):
    _fake_pipeline(monkeypatch, lambda g, v, s, z: (s, float("nan")))
    res = calibrate(loads(SOURCE, filename="demo.tex"), n=2, max_iter=4)
    assert not res.converged and "undefined" in res.message and len(res.history) == 1


def test_nothing_to_calibrate_and_with_inputs():
    arch = loads(SOURCE, filename="demo.tex")
    with pytest.raises(OptionError):
        calibrate(arch, n=2, variables=("angle",))
    new = with_inputs(arch, {("weft", "z"): (0.5, 7.0)})
    assert new.genus("weft").stochastic["z"].input_zeta == 7.0 and new.genus("weft").zeta("z") == 7.0
    assert new.genus("weft").stochastic["z"].zeta == 3.0  # the target stays
    assert arch.genus("weft").stochastic["z"].input_zeta is None  # the original is not modified
    assert np.isclose(new.genus("warp").stochastic["xi"].sigma, 0.02)


def test_rewrite_profiles_replaces_or_adds():
    from textile_dsl.stats.calibration import rewrite_profiles

    phi = np.arange(8) * 0.5 + 0.25
    vals = 0.05 * np.sin(2 * np.pi * phi / 4.0)
    new = rewrite_profiles(SOURCE, {("warp", "z"): (phi, vals), ("weft", "xi"): (phi, vals / 2)})
    arch = loads(new, filename="p.tex")
    assert arch.genus("warp").profile("z")(phi) == pytest.approx(vals, abs=1e-5)
    assert arch.genus("weft").profile("xi")(phi) == pytest.approx(vals / 2, abs=1e-5)
    # the weft z profile and all stochastic statements are unchanged
    assert arch.genus("weft").profile("z")(1.0) == pytest.approx(-0.07)
    assert new.count("stochastic") == SOURCE.count("stochastic")
    assert "profile z [1.0: 0.07, 3.0: -0.07]" not in new and "profile z [1.0: -0.07, 3.0: 0.07]" in new


def test_curve_calibration_removes_a_correction_shift(monkeypatch):
    """Fake generator whose corrections lift the warp z curve by 4 um: the input curve is lowered."""
    shift = 0.004

    def fake_run(topo, n, **kw):
        return types.SimpleNamespace(stats=("final", topo), trial_stats=("trial", topo), elapsed=0.0)

    def fake_collate(tagged, _topo, **kw):
        which, topo = tagged
        genera = {}
        for g in topo.architecture.genera:
            phi = (np.arange(40) + 0.5) * g.period / 40
            inp = {v: g.profile(v)(phi) for v in ("xi", "z")}
            cur = {
                v: inp[v] + (shift if (which == "final" and g.name == "warp" and v == "z") else 0.0)
                for v in inp
            }
            tgt = {v: g.target_profile(v)(phi) for v in ("xi", "z")}
            genera[g.name] = types.SimpleNamespace(
                sigma={v: st.sigma for v, st in g.stochastic.items()},
                zeta={v: st.zeta for v, st in g.stochastic.items()},
                phi=phi,
                curves=cur,
                input_curves=inp,
                target_curves=tgt,
                reference_curve=tgt.__getitem__,
                curve_scale=lambda v: 0.124,
                thickness=0.124,
            )
        return types.SimpleNamespace(genera=genera)

    monkeypatch.setattr(ensemble_mod, "run_ensemble", fake_run)
    monkeypatch.setattr(collation_mod, "collate", fake_collate)
    arch = loads(SOURCE, filename="demo.tex")
    res = calibrate(arch, n=2, curves=True, max_iter=4)
    assert res.converged, res.message
    assert len(res.history) == 2
    assert res.history[0]["curve_errors"][("warp", "z")] == pytest.approx(shift / 0.124)
    assert set(res.profiles) == {("warp", "z")}  # no other curve shifted: left as written
    cal = loads(res.tex, filename="cal.tex")
    phi = (np.arange(40) + 0.5) * 0.1
    assert cal.genus("warp").profile("z")(phi) == pytest.approx(
        arch.genus("warp").profile("z")(phi) - shift, abs=1e-5
    )
    # the target curve stays as written; the input curve follows it on lines of its own
    assert cal.genus("warp").target_profile("z").points == arch.genus("warp").profile("z").points
    assert "    profile z [1.0: 0.07, 3.0: -0.07]\n      input [" in res.tex
    assert "curve" in before_after_table(res)


def test_cli_calibrate_real_run_writes_files(tmp_path, capsys):
    """A real (tiny) run: one iteration cannot converge -> exit 1, clear message, files still written."""
    from textile_dsl.cli import main

    out = tmp_path / "pw.tex"
    rc = main(
        [
            "calibrate",
            "plain_weave",
            "-n",
            "3",
            "--workers",
            "1",
            "--quiet",
            "--max-iter",
            "1",
            "--tol-sigma",
            "0.0001",
            "-o",
            str(out),
        ]
    )
    assert rc == 1
    err = capsys.readouterr().err
    assert "not converged after 1 iterations" in err
    text = out.read_text()
    assert text.startswith("# NOT CONVERGED")
    cal = loads(text, filename="pw.tex")
    assert cal.genus("warp").stochastic["xi"].sigma == pytest.approx(0.02)  # iteration 0 = the targets
    assert "| warp | xi |" in (tmp_path / "pw.md").read_text()
    assert main(["calibrate", "plain_weave", "--variables", "width", "-o", str(out)]) == 2


def _value_spans(text, keys):
    """Offsets of the written sigma/zeta values of the stochastic statements ``keys``."""
    from textile_dsl.language import ast
    from textile_dsl.language.parser import parse_syntax
    from textile_dsl.language.source_edit import span_offsets

    out = []
    for g in parse_syntax(text).statements:
        if isinstance(g, ast.GenusNode):
            for st in g.statements:
                if isinstance(st, ast.StochasticStmt) and (g.name.text, st.variable.text) in keys:
                    out += [span_offsets(text, it.value.span) for it in st.items]
    return out


def _tokens_outside(text, spans):
    from textile_dsl.language.parser import get_lark

    return [(t.type, str(t)) for t in get_lark().lex(text) if not any(a <= t.start_pos < b for a, b in spans)]


@pytest.mark.parametrize(
    "name",
    [
        "demo",
        str(Path(__file__).parent / "data/legacy/plain_weave.tex"),
        str(Path(__file__).parent / "data/legacy/triaxial_braid.tex"),
        "angle_interlock",
    ],
)
def test_calibrated_file_differs_only_in_the_calibrated_values(name):
    """Span-based rewrite: the token streams agree outside the calibrated values, and so do the lines."""
    from textile_dsl.language.parser import parse_syntax, read_source
    from textile_dsl.language.source_edit import find_genus, find_stochastic, inherits_from

    text = SOURCE if name == "demo" else read_source(name)[0]
    arch = loads(text, filename="x.tex")
    tree = parse_syntax(text)
    # every other statement that a genus block writes itself and no other genus takes (lines
    # shared through templates get lines of their own: tests/test_calibration_inheritance.py)
    names = [g.name for g in arch.genera]
    keys = [
        (g.name, v)
        for g in arch.genera
        for v in g.stochastic
        if find_stochastic(find_genus(tree, g.name), v) is not None
        and not any(inherits_from(tree, h, g.name, find_stochastic, v) for h in names)
    ][::2]
    assert keys
    vals = {k: (0.0123456 * (i + 1), 1.5 + i) for i, k in enumerate(keys)}
    new = rewrite_stochastic(text, vals)
    again = loads(new, filename="new.tex")  # re-parses
    for (g, v), (s, z) in vals.items():
        assert again.genus(g).stochastic[v].sigma == pytest.approx(float(f"{s:.5g}"))
        assert again.genus(g).stochastic[v].zeta == pytest.approx(z)
    for g in arch.genera:  # everything else means the same
        for v, st in g.stochastic.items():
            if (g.name, v) not in vals:
                assert (again.genus(g.name).sigma(v), again.genus(g.name).zeta(v)) == (st.sigma, st.zeta)
    old_spans, new_spans = _value_spans(text, vals), _value_spans(new, vals)
    assert len(old_spans) == len(new_spans) == 2 * len(vals)
    assert _tokens_outside(text, old_spans) == _tokens_outside(new, new_spans)

    # byte for byte outside the values: cut them out of both texts
    def cut(t, spans):
        return "".join(
            t[a:b]
            for a, b in zip([0] + [e for _, e in sorted(spans)], [s for s, _ in sorted(spans)] + [len(t)])
        )

    assert cut(text, old_spans) == cut(new, new_spans)
    changed = {i for i, (a, b) in enumerate(zip(text.splitlines(), new.splitlines())) if a != b}
    value_lines = {text.count("\n", 0, a) for a, _ in old_spans}
    assert changed <= value_lines and len(text.splitlines()) == len(new.splitlines())


def test_rewrite_profiles_into_a_one_line_genus():
    """A genus whose '}' ends a line of statements: the new profile goes on its own line inside it."""
    from textile_dsl.stats.calibration import rewrite_profiles

    src = (
        "textile t { cell 4 x 4; thickness 0.3\n"
        "  genus w { direction x; tows 2; section area 0.1 aspect 8; stochastic z sigma 0.01 zeta 2 }\n"
        "  genus f { direction y; tows 2; section area 0.1 aspect 8 }\n"
        "  crossings w/f pattern plain }\n"
    )
    phi = np.array([0.5, 1.5, 2.5, 3.5])
    new = rewrite_profiles(src, {("w", "z"): (phi, np.array([0.01, 0.0, -0.01, 0.0]))})
    arch = loads(new)
    assert arch.genus("w").profile("z")(phi) == pytest.approx([0.01, 0.0, -0.01, 0.0])
    assert arch.genus("f").profile("z")(phi) == pytest.approx(0.0)
    lines = new.splitlines()
    assert lines[1] == src.splitlines()[1][: -len(" }")] and lines[3] == "  }"


def test_source_edits_refuse_overlaps():
    from textile_dsl.errors import SourceSpan
    from textile_dsl.language.source_edit import Edit, apply_edits

    text = "abc\ndef\n"
    assert apply_edits(
        text, [Edit(SourceSpan("f", 2, 2, 2, 3), "X"), Edit(SourceSpan("f", 1, 1, 1, 1), ">")]
    ) == (">abc\ndXf\n")
    with pytest.raises(ValueError, match="overlapping"):
        apply_edits(text, [Edit(SourceSpan("f", 1, 1, 1, 3), "X"), Edit(SourceSpan("f", 1, 2, 1, 4), "Y")])


def test_max_iter_is_named_as_a_parameter_by_the_library_and_as_an_option_by_the_cli(capsys):
    from textile_dsl.cli import main

    with pytest.raises(OptionError, match=r"^max_iter must be at least 1, not 0$"):
        calibrate(loads(SOURCE, filename="demo.tex"), n=2, max_iter=0)
    assert main(["calibrate", "plain_weave", "--max-iter", "0", "--quiet"]) == 2
    assert "--max-iter must be at least 1" in capsys.readouterr().err


def test_not_converged_message_names_parameters_and_the_cli_maps_them(monkeypatch):
    from textile_dsl.cli.calibrate import cli_message

    _fake_pipeline(monkeypatch, lambda g, v, s, z: (min(s, 0.012), z))
    res = calibrate(loads(SOURCE, filename="demo.tex"), n=2, max_iter=2)
    assert "(max_iter)" in res.message and "(n)" in res.message and "--" not in res.message
    cli = cli_message(res.message)
    assert "(--max-iter)" in cli and "(-n)" in cli
