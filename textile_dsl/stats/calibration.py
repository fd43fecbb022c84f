"""Calibration of the generator's input statistics to target output statistics (Section 3.5).

The corrections (discretisation, edge retreat, z-ordering, smoothing) change
the statistics of the tows, so the file's sigma and zeta -- the *targets*,
measured on real specimens -- are not reproduced exactly when used as input.
:func:`calibrate` iterates the *input* sigma and zeta of every calibrated
(genus, variable) until an ensemble's measured output hits the targets:

* iteration 0 uses the file's inputs (the targets, when the file gives no separate
  ``input`` values);
* afterwards each input is updated in log space,
  ``log p_in <- log p_in + (log target - log p_out) / g``, where the gain ``g``
  is the secant slope ``d log p_out / d log p_in`` of that parameter estimated
  from the last two iterations (1 at the first step, clipped to [0.25, 4]);
  a step never changes an input by more than a factor 2;
* every iteration reuses the same specimen seeds (common random numbers), so
  the sampling noise of the ensemble does not prevent convergence;
* it stops when every |output / target - 1| is within ``tol_sigma`` /
  ``tol_zeta``, or after ``max_iter`` iterations with a message naming the
  parameters that did not converge (:class:`CalibrationError` from the CLI);
* a parameter whose output does not follow its input (a step of more than 5 % moved the output
  by less than a tenth of it, or the wrong way: a correction, not the input, sets it) is held at
  the input of the iterate nearest its target and no longer moved; the best iterate is the one
  with the smallest largest error of the others (and the curves), and the message names it.

:func:`rewrite_inputs` writes the calibrated values into the source text **beside** the
targets (``sigma 0.034 mm input 0.041 mm``), and :func:`rewrite_profile_inputs` the calibrated
curves after the target curves (``profile z [...] input [...]``): the targets, comments, layout
and other statements are kept byte for byte, so the calibrated file still says what was
measured (Table 3) and ``ensemble`` on it compares its output with those targets.
(:func:`rewrite_stochastic` and :func:`rewrite_profiles` replace the written values themselves.)

Curve deviations are measured per variable (:data:`~textile_dsl.stats.collation.CURVE_SCALE`):
the locus in tow thicknesses, area and aspect relative to their mean, the angle in degrees.

Notes
-----
Cost: ``iterations x`` one ensemble (:func:`~textile_dsl.stats.ensemble.run_ensemble`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from textile_dsl.errors import OptionError, TextileError
from textile_dsl.language import ast
from textile_dsl.language.model import VARIABLES, Profile, Stochastic
from textile_dsl.language.parser import parse_architecture, parse_syntax
from textile_dsl.language.source_edit import (
    Edit,
    apply_edits,
    find_genus,
    find_profile,
    find_stochastic,
    inherits_from,
    insert_before_close,
    profile_input_edit,
    statement_owner,
    stochastic_edits,
    stochastic_input_edits,
    unshare_edits,
)

__all__ = [
    "CalibrationError",
    "CalibrationResult",
    "calibrate",
    "targets_of",
    "with_inputs",
    "rewrite_inputs",
    "rewrite_profile_inputs",
    "rewrite_stochastic",
    "rewrite_profiles",
    "inputs_of",
    "before_after_table",
]


class CalibrationError(TextileError):
    """The calibration did not reach its targets within the allowed iterations."""

    exit_code = 1


def targets_of(arch, variables=None) -> dict:
    """Target ``(sigma, zeta)`` per ``(genus, variable)`` with sigma > 0 in the architecture."""
    out = {}
    for g in arch.genera:
        for v in VARIABLES:
            if variables is not None and v not in variables:
                continue
            st = g.stochastic.get(v)
            if st is not None and st.sigma > 0:
                out[(g.name, v)] = (float(st.sigma), float(st.zeta))
    return out


def inputs_of(arch, keys) -> dict:
    """The generator's ``(sigma, zeta)`` for each ``(genus, variable)`` key (its input, else its target)."""
    out = {}
    for g, v in keys:
        st = arch.genus(g).stochastic[v]
        out[(g, v)] = (float(st.generator_sigma), float(st.generator_zeta))
    return out


def with_inputs(arch, inputs: dict, profiles: dict | None = None):
    """A deep copy of ``arch`` whose generator is given ``inputs`` and, optionally, new profiles.

    The targets stay: ``inputs`` ``(genus, variable) -> (sigma, zeta)`` become the
    :class:`Stochastic` ``input_sigma`` / ``input_zeta``; ``profiles`` maps ``(genus, variable) ->
    (phi, values)``, the generator's profile becomes the periodic piecewise-linear curve through
    those points over the genus period and the target curve is kept in ``target_profiles``.
    """
    new = arch.model_copy(deep=True)
    new.source_text = arch.source_text
    new.source_file = arch.source_file
    for (gname, v), (phi, vals) in (profiles or {}).items():
        g = new.genus(gname)
        old = g.profiles.get(v)
        if v not in g.target_profiles and old is not None:
            g.target_profiles[v] = old
        g.profiles[v] = Profile(
            variable=v,
            period=float(g.period),
            points=[(float(a), float(b)) for a, b in zip(phi, vals)],
            span=None if old is None else old.span,
        )
    for (gname, v), (sig, zet) in inputs.items():
        g = new.genus(gname)
        old = g.stochastic.get(v)
        g.stochastic[v] = Stochastic(
            variable=v,
            sigma=float(sig) if old is None else old.sigma,
            zeta=float(zet) if old is None else old.zeta,
            input_sigma=float(sig),
            input_zeta=float(zet),
            span=None if old is None else old.span,
        )
    return new


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes
    ----------
    architecture : Architecture
        With the calibrated (best) inputs.
    targets : dict
        ``(genus, variable) -> (sigma, zeta)`` targets.
    inputs : dict
        The calibrated inputs.
    outputs : dict
        Output statistics of the calibrated inputs.
    history : list[dict]
        Per iteration: ``inputs``, ``outputs``, ``max_error``.
    converged : bool
    message : str
    tex : str or None
        The calibrated source text (when the architecture came from a file).
    profiles : dict
        ``(genus, variable) -> (phi, values)`` calibrated input curves (with ``curves``).
    curve_errors : dict
        ``(genus, variable) -> max |output - target curve|`` of the kept iterate, in the
        variable's unit (:meth:`~textile_dsl.stats.collation.GenusCollation.curve_scale`: tow
        thicknesses for xi and z, fractions of the mean for area and aspect, degrees for angle).
    curve_tol : dict
        The tolerance of each variable's curve, in the same units.
    """

    architecture: object
    targets: dict
    inputs: dict
    outputs: dict
    history: list = field(default_factory=list)
    converged: bool = False
    message: str = ""
    tex: str | None = None
    profiles: dict = field(default_factory=dict)
    curve_errors: dict = field(default_factory=dict)
    curve_tol: dict = field(default_factory=dict)


def _errors(outputs, targets):
    return {k: (outputs[k][0] / t[0] - 1.0, outputs[k][1] / t[1] - 1.0) for k, t in targets.items()}


def calibrate(
    arch,
    n: int = 200,
    seed: int = 0,
    cells=(1, 1),
    size=None,
    grid=None,
    spacing=None,
    procedure: str = "markov",
    variables=("xi", "z"),
    tol_sigma: float = 0.02,
    tol_zeta: float = 0.05,
    max_iter: int = 6,
    workers=None,
    scheduler=None,
    callback=None,
    collate_kw: dict | None = None,
    curves=False,
    curve_tol=None,
) -> CalibrationResult:
    """Iterate input sigma and zeta until the ensemble's output statistics hit the targets.

    Parameters
    ----------
    arch : Architecture
        The targets are its stochastic parameters' targets and its target curves; the first
        iteration gives the generator the file's inputs (the targets where it states none).
    n, seed, cells, size, grid, spacing, procedure, workers, scheduler
        Passed to :func:`~textile_dsl.stats.ensemble.run_ensemble` (same seeds every iteration).
    variables : sequence of str or None
        Variables to calibrate (default the tow locus, ``xi`` and ``z``); None: all with sigma > 0.
    tol_sigma, tol_zeta : float
        Relative tolerances on the outputs.
    max_iter : int
        Ensembles to run at most (iteration 0 included).
    callback : callable(iteration, done, total), optional
        Progress of each ensemble.
    collate_kw : dict, optional
        Passed to :func:`~textile_dsl.stats.collation.collate`.
    curves : bool or sequence of str
        Also calibrate the systematic curves of these variables (True: the calibrated
        variables): the input profile becomes ``target - (final - trial)`` on the N_phi
        reference points, where ``final - trial`` is the shift the corrections cause in
        the same ensemble (its sampling noise largely cancels), smoothed by a periodic
        3-point average.  Converged when ``max |final - trial + input - target|`` is
        within each variable's curve tolerance.
    curve_tol : None, float or dict
        Tolerances of the curves (:func:`~textile_dsl.stats.collation.curve_tolerances`):
        default 2 % of the tow thickness for xi and z, 2 % of the mean for area and aspect,
        0.5 deg for the angle; a number sets the relative ones.

    Returns
    -------
    CalibrationResult
        ``converged`` False (and ``message`` explaining why) when the targets
        were not reached; the best iterate is returned in any case.
    """
    from textile_dsl.stats.collation import collate, curve_tolerances
    from textile_dsl.stats.ensemble import run_ensemble
    from textile_dsl.topology.compiler import compile_topology

    if max_iter < 1:
        raise OptionError(f"max_iter must be at least 1, not {max_iter}")
    targets = targets_of(arch, variables)
    if not targets:
        raise OptionError(
            "nothing to calibrate: no stochastic variable with sigma > 0"
            + (f" among {', '.join(variables)}" if variables else "")
        )
    collate_kw = dict(collate_kw or {})
    collate_kw.setdefault("variables", tuple(sorted({v for _, v in targets}, key=VARIABLES.index)))
    if curves is True:
        curve_vars = tuple(sorted({v for _, v in targets}, key=VARIABLES.index))
    else:
        curve_vars = tuple(curves or ())
    if curve_vars:
        collate_kw["variables"] = tuple(
            sorted(set(collate_kw["variables"]) | set(curve_vars), key=VARIABLES.index)
        )
    tols = curve_tolerances(curve_tol)
    inputs = inputs_of(arch, targets)
    profiles: dict = {}
    history: list[dict[str, Any]] = []
    frozen: dict[tuple[Any, int], float] = {}  # (key, 0 sigma | 1 zeta) -> held input
    tol_c = (tol_sigma, tol_zeta)

    def score(h: dict) -> float:
        """Max error / tolerance over the parameters that follow their inputs, and the curves."""
        e = [
            abs(err[c]) / tol_c[c]
            for k, err in h["errors"].items()
            for c in (0, 1)
            if (k, c) not in frozen and np.isfinite(err[c])
        ]
        cur = [v / tols[k[1]] for k, v in h["curve_errors"].items()]
        return max(e + cur, default=0.0)

    def nearest(k, c: int) -> float:
        """The input of parameter ``(k, c)`` in the iterate where its output was nearest the target."""
        h = min(history, key=lambda h: abs(h["errors"][k][c]))
        return float(h["inputs"][k][c])

    prev = None
    message = ""
    for it in range(max_iter):
        a = with_inputs(arch, inputs, profiles)
        topo = (
            compile_topology(a, cells=None, size=size)
            if size is not None
            else compile_topology(a, cells=cells)
        )
        cb = (lambda d, t, it=it: callback(it, d, t)) if callback else None
        res = run_ensemble(
            topo,
            n,
            seed=seed,
            grid=grid,
            spacing=spacing,
            procedure=procedure,
            workers=workers,
            scheduler=scheduler,
            keep_trial=bool(curve_vars),
            callback=cb,
        )
        col = collate(res.stats, topo, **collate_kw)
        outputs = {}
        for g, v in targets:
            gc = col.genera.get(g)
            outputs[(g, v)] = (float("nan"), float("nan")) if gc is None else (gc.sigma[v], gc.zeta[v])
        errs = _errors(outputs, targets)
        bad_nan = [k for k, e in errs.items() if not (np.isfinite(e[0]) and np.isfinite(e[1]))]
        maxerr = max(
            (
                max(abs(e[0]) / tol_sigma, abs(e[1]) / tol_zeta)
                for e in errs.values()
                if np.isfinite(e[0]) and np.isfinite(e[1])
            ),
            default=float("inf"),
        )
        cerr = {}
        new_profiles = {}
        if curve_vars:
            assert res.trial_stats is not None  # run with keep_trial
            tcol = collate(res.trial_stats, topo, **collate_kw)
            for gname, gc in col.genera.items():
                tg = tcol.genera.get(gname)
                for v in curve_vars:
                    if tg is None or v not in gc.curves:
                        continue
                    key = (gname, v)
                    phi, tgt = gc.phi.copy(), gc.reference_curve(v).copy()  # the file's target curve
                    scale = gc.curve_scale(v)
                    shift = gc.curves[v] - tg.curves[v]
                    e = shift + gc.input_curves[v] - tgt
                    cerr[key] = float(np.nanmax(np.abs(e)) / scale)
                    sm = (np.roll(shift, 1) + shift + np.roll(shift, -1)) / 3.0
                    if key in profiles or np.nanmax(np.abs(sm)) > 0.1 * tols[v] * scale:
                        new_profiles[key] = (phi, tgt - sm)  # else: no significant shift, keep the file's
            maxerr = max(maxerr, max((c / tols[k[1]] for k, c in cerr.items()), default=0.0))
        history.append(
            {
                "iteration": it,
                "inputs": dict(inputs),
                "outputs": outputs,
                "errors": errs,
                "max_error": maxerr,
                "elapsed": res.elapsed,
                "profiles": dict(profiles),
                "curve_errors": cerr,
            }
        )
        if bad_nan:
            names = ", ".join(f"{g}.{v}" for g, v in bad_nan)
            message = (
                f"cannot calibrate {names}: the output sigma or zeta is undefined "
                "(no sections measured, or tows too short to resolve zeta)"
            )
            break
        if score(history[-1]) <= 1.0:
            break
        # secant update in log space, per parameter
        new = {}
        for k, (si, zi) in inputs.items():
            so, zo = outputs[k]
            st, zt = targets[k]
            gains = [1.0, 1.0]
            if prev is not None:
                (psi, pzi), (pso, pzo) = prev["inputs"][k], prev["outputs"][k]
                for c, (xin, xout, pin, pout) in enumerate(((si, so, psi, pso), (zi, zo, pzi, pzo))):
                    dx = np.log(xin) - np.log(pin)
                    if abs(dx) > 1e-6 and pout > 0 and xout > 0:
                        raw = (np.log(xout) - np.log(pout)) / dx
                        if abs(dx) > 0.05 and raw < 0.1 and (k, c) not in frozen:
                            # the output does not follow this input (a correction sets it): keep
                            # the input of the iterate nearest the target and stop moving it
                            frozen[(k, c)] = nearest(k, c)
                        gains[c] = float(np.clip(raw, 0.25, 4.0))
            step_s = np.clip((np.log(st) - np.log(so)) / gains[0], -np.log(2), np.log(2))
            step_z = np.clip((np.log(zt) - np.log(zo)) / gains[1], -np.log(2), np.log(2))
            new[k] = (
                frozen.get((k, 0), float(si * np.exp(step_s))),
                frozen.get((k, 1), float(zi * np.exp(step_z))),
            )
        prev = history[-1]
        inputs = new
        profiles = new_profiles
    best = min(history, key=score)
    errs = best["errors"]
    off = [
        f"{g}.{v} (sigma {errs[(g, v)][0]:+.1%}, zeta {errs[(g, v)][1]:+.1%})"
        for (g, v) in targets
        if not (abs(errs[(g, v)][0]) <= tol_sigma and abs(errs[(g, v)][1]) <= tol_zeta)
    ]
    off += [
        f"{g}.{v} curve ({_curve_text_of(v, c)}, tolerance {_curve_text_of(v, tols[v])})"
        for (g, v), c in best.get("curve_errors", {}).items()
        if c > tols[v]
    ]
    stuck = sorted({f"{g}.{v} {('sigma', 'zeta')[c]}" for ((g, v), c) in frozen})
    if not message and not off:
        message = f"converged in {len(history)} iteration(s)"
    elif not message:
        message = (
            f"not converged after {len(history)} iterations (tolerances sigma {tol_sigma:.0%}, "
            f"zeta {tol_zeta:.0%}); still off: {', '.join(off)}. The best iterate "
            f"(iteration {best['iteration']}) is kept"
            + (
                f"; {', '.join(stuck)} did not follow their inputs (held at the input nearest the "
                "target: a correction, not the input, sets them)"
                if stuck
                else ""
            )
            + "; try more iterations (max_iter) or a larger ensemble (n) to reduce the sampling noise"
        )
    converged = message.startswith("converged")
    cal = with_inputs(arch, best["inputs"], best["profiles"])
    tex = None
    if arch.source_text:
        tex = rewrite_inputs(arch.source_text, best["inputs"], arch)
        if best["profiles"]:
            tex = rewrite_profile_inputs(tex, best["profiles"], arch)
    return CalibrationResult(
        architecture=cal,
        targets=targets,
        inputs=best["inputs"],
        outputs=best["outputs"],
        history=history,
        converged=converged,
        message=message,
        tex=tex,
        profiles=best["profiles"],
        curve_errors=best.get("curve_errors", {}),
        curve_tol=tols,
    )


def _curve_text_of(v: str, x: float) -> str:
    """A curve deviation in its variable's unit (:data:`~textile_dsl.stats.collation.CURVE_SCALE`)."""
    if v == "angle":
        return f"{x:.2f} deg"
    what = {"xi": "tow thickness", "z": "tow thickness", "area": "mean area", "aspect": "mean aspect ratio"}[
        v
    ]
    return f"{x:.1%} of the {what}"


_SIGMA_UNIT = {"xi": " mm", "z": " mm", "area": " mm2", "aspect": "", "angle": " deg"}
_VALUE_UNIT = _SIGMA_UNIT


def _fmt(x: float) -> str:
    return f"{x:.5g}"


def rewrite_stochastic(text: str, values: dict) -> str:
    """Replace the sigma/zeta values of ``stochastic`` statements, keeping everything else.

    The values are found through the syntax tree (:func:`~textile_dsl.language.parser.parse_syntax`)
    and replaced at their source spans (:mod:`textile_dsl.language.source_edit`): only the
    written number (and unit) of each calibrated sigma and zeta changes.

    Parameters
    ----------
    text : str
        ``.tex`` source.
    values : dict
        ``(genus, variable) -> (sigma, zeta)`` in model units (mm, mm^2, deg).

    Returns
    -------
    str
        The new source.  Every rewritten number carries an explicit unit
        (``mm``, ``mm2``, ``deg``; none for the aspect ratio), so the file's
        ``units`` statement cannot change its meaning.

    Raises
    ------
    OptionError
        If a requested ``(genus, variable)`` has no ``stochastic`` statement.
    DSLSyntaxError
        If ``text`` is not a valid ``.tex`` source.

    Notes
    -----
    Linear in the length of the source.
    """
    return _edit_stochastic(text, values, stochastic_edits, inputs=False)


def _own_blocks(text: str, keys) -> tuple[str, Any]:
    """``text`` with every genus of ``keys`` that a shared block declares given a block of its own."""
    tree = parse_syntax(text)
    edits = unshare_edits(text, tree, {g for g, _ in keys})
    if edits:
        text = apply_edits(text, edits)
        tree = parse_syntax(text)
    return text, tree


def _block_indent(genus) -> str:
    return " " * (genus.span.column - 1 + 2)


def _stochastic_text(v: str, st: Stochastic, given: tuple[float, float] | None = None) -> str:
    """``stochastic V sigma S [input SI] zeta Z [input ZI]`` of a model line, ``given`` its new inputs."""
    sig_in, zet_in = given if given is not None else (st.input_sigma, st.input_zeta)
    unit = _SIGMA_UNIT.get(v, "")
    sigma = _fmt(st.sigma) + unit + ("" if sig_in is None else " input " + _fmt(sig_in) + unit)
    zeta = _fmt(st.zeta) + " mm" + ("" if zet_in is None else " input " + _fmt(zet_in) + " mm")
    return f"stochastic {v} sigma {sigma} zeta {zeta}"


def _add_line(pending: dict, node, line: str) -> None:
    """Queue ``line`` (indented, no newline) for the end of genus block ``node``."""
    pending.setdefault(node.name.text, (node, []))[1].append(line)


def _line_edits(text: str, pending: dict) -> list[Edit]:
    """One edit per genus block adding its queued lines before its closing brace."""
    return [insert_before_close(text, node, "\n".join(lines)) for node, lines in pending.values()]


def _keep_inheritors(tree, keys, find, kept, pending: dict) -> None:
    """Queue lines that keep what a genus had when the template line it takes is edited or added.

    Every genus not in ``keys`` that takes its statement of a variable through a genus of
    ``keys`` (:func:`~textile_dsl.language.source_edit.inherits_from`) gets ``kept(genus,
    variable, indent)`` as a line of its own.
    """
    nodes = [n for n in tree.statements if isinstance(n, ast.GenusNode)]
    for g, v in keys:
        for node in nodes:
            h = node.name.text
            if (h, v) not in keys and inherits_from(tree, h, g, find, v):
                line = kept(h, v, _block_indent(node))
                _add_line(
                    pending, node, _block_indent(node) + line + f"   # kept: {g}'s line is calibrated for {g}"
                )


def _edit_stochastic(text: str, values: dict, edits_of, *, inputs: bool, arch=None) -> str:
    """``text`` with the (sigma, zeta) of ``values`` written by the source edits ``edits_of`` makes.

    ``inputs``: the values are generator inputs written beside the targets (else they replace
    them).  A genus without a line of its own gets one; see :func:`rewrite_inputs`.
    """
    text, tree = _own_blocks(text, values)
    models: list = [arch]

    def model():
        if models[0] is None:
            models[0] = parse_architecture(text)
        return models[0]

    own: dict = {}
    pending: dict = {}
    missing = []
    for g, v in values:
        node = find_genus(tree, g)
        owner = statement_owner(tree, g, find_stochastic, v)
        if node is None or owner is None:
            missing.append((g, v))
        elif owner is node:
            own[(g, v)] = values[(g, v)]
        else:
            st = model().genus(g).stochastic[v]
            if not inputs:
                st = Stochastic(variable=v, sigma=values[(g, v)][0], zeta=values[(g, v)][1])
            line = _stochastic_text(v, st, values[(g, v)] if inputs else None)
            note = f"   # calibrated: {g}'s own line (it had {owner.name.text}'s)"
            _add_line(pending, node, _block_indent(node) + line + note)
    if missing:
        what = "write an input into" if inputs else "rewrite"
        raise OptionError(
            f"no stochastic statement to {what} for " + ", ".join(f"{g}.{v}" for g, v in missing)
        )
    reps = {
        (g, v): {"sigma": _fmt(sig) + _SIGMA_UNIT.get(v, ""), "zeta": _fmt(zet) + " mm"}
        for (g, v), (sig, zet) in own.items()
    }
    edits, _ = edits_of(tree, reps)
    _keep_inheritors(
        tree,
        values,
        find_stochastic,
        lambda h, v, _: _stochastic_text(v, model().genus(h).stochastic[v]),
        pending,
    )
    return apply_edits(text, edits + _line_edits(text, pending))


def rewrite_profiles(text: str, profiles: dict, per_line: int = 6) -> str:
    """Replace (or add) ``profile`` statements by tabulated curves, keeping everything else.

    Parameters
    ----------
    text : str
    profiles : dict
        ``(genus, variable) -> (phi, values)`` in mm and model units; written over the
        genus period with explicit units, ``per_line`` points per line.  A genus' existing
        ``profile`` statement of the variable is replaced at its source span; without one, the
        new statement is added as the last line of the genus block.

    Raises
    ------
    OptionError
        If a genus is not in the source.

    Notes
    -----
    Linear in the length of the source and the number of points.
    """

    def write(text, genus, stmt, gname, v, phi, vals):
        indent = _block_indent(genus)
        body = _points_text(phi, vals, v, indent, f"profile {v} ", per_line)
        if stmt is not None:
            return Edit(stmt.span, body), None
        return None, indent + body + "   # calibrated"

    return _edit_profiles(text, profiles, None, per_line, write)


def _edit_profiles(text: str, profiles: dict, arch, per_line: int, write) -> str:
    """``text`` with the curves of ``profiles`` written by ``write``, genera that take a changed
    line through a template keeping theirs (:func:`_keep_profiles`).

    ``write(text, genus, stmt, name, variable, phi, values)`` gives ``(edit or None, line or
    None)``: an edit of the genus' ``profile`` statement ``stmt`` (None when the block has none)
    in ``text`` (the source after shared blocks are split), or a line to add at the end of the
    block.
    """
    text, tree = _own_blocks(text, profiles)
    edits = []
    pending: dict = {}
    for (gname, v), (phi, vals) in profiles.items():
        genus = find_genus(tree, gname)
        if genus is None:
            raise OptionError(f"no genus {gname!r} in the source to rewrite")
        edit, line = write(text, genus, find_profile(genus, v), gname, v, phi, vals)
        if edit is not None:
            edits.append(edit)
        if line is not None:
            _add_line(pending, genus, line)
    _keep_profiles(text, tree, profiles, arch, per_line, pending)
    return apply_edits(text, edits + _line_edits(text, pending))


def _keep_profiles(text: str, tree, keys, arch, per_line: int, pending: dict) -> None:
    """Queue own ``profile`` lines (the model's target and input curves) for genera inheriting a changed one."""
    if not any(
        inherits_from(tree, n.name.text, g, find_profile, v)
        for g, v in keys
        for n in tree.statements
        if isinstance(n, ast.GenusNode)
    ):
        return
    model = arch if arch is not None else parse_architecture(text)

    def kept(h: str, v: str, indent: str) -> str:
        g = model.genus(h)
        line = _curve_text(g.target_profile(v), v, indent, f"profile {v} ", per_line)
        if v in g.target_profiles:
            line += "\n" + indent + "  " + _curve_text(g.profile(v), v, indent + "  ", "input ", per_line)
        return line

    _keep_inheritors(tree, keys, find_profile, kept, pending)


def _points_text(phi, vals, v: str, indent: str, head: str, per_line: int) -> str:
    """``head[s mm: value unit, ...]`` with ``per_line`` points a line, continuation lines under the '['."""
    pts = [f"{a:.4f} mm: {b:.5f}{_VALUE_UNIT[v]}" for a, b in zip(phi, vals)]
    rows = [", ".join(pts[k : k + per_line]) for k in range(0, len(pts), per_line)]
    pad = " " * len(head + "[")
    return head + "[" + (",\n" + indent + pad).join(rows) + "]"


def _curve_text(profile, v: str, indent: str, head: str, per_line: int) -> str:
    """A model :class:`Profile` as the values of a ``profile`` statement (constant or points)."""
    if profile.is_constant:
        return head + f"{_fmt(profile.points[0][1])}{_VALUE_UNIT[v]}"
    phi = [a for a, _ in profile.points]
    vals = [b for _, b in profile.points]
    return _points_text(phi, vals, v, indent, head, per_line)


def rewrite_inputs(text: str, values: dict, arch=None) -> str:
    """Write the generator's input sigma/zeta beside the targets of ``stochastic`` statements.

    ``sigma 0.034 mm zeta 3.65 mm`` becomes ``sigma 0.034 mm input 0.041 mm zeta 3.65 mm input
    3.2 mm``; an existing ``input`` value is replaced.  The targets, comments and every other
    byte stay as they were (:func:`~textile_dsl.language.source_edit.stochastic_input_edits`).

    Parameters
    ----------
    text : str
        ``.tex`` source.
    values : dict
        ``(genus, variable) -> (sigma, zeta)`` inputs in model units (mm, mm^2, deg), written
        with explicit units.
    arch : Architecture, optional
        The model of ``text`` (parsed from ``text`` when needed and not given): a genus whose
        ``stochastic`` line is its template's (``like``) gets a line of its own, the model's
        targets with the inputs beside them, and a genus that inherits a line given an input
        keeps what it had (a line of its own).  A shared block (``genus a, b { ... }``) that
        holds a calibrated genus is first split (:func:`~textile_dsl.language.source_edit.unshare_edits`),
        so every genus carries its own inputs.

    Raises
    ------
    OptionError
        If a requested ``(genus, variable)`` has no target (no ``stochastic`` line in its block
        or its templates).

    Examples
    --------
    >>> src = "textile t { genus w { stochastic z sigma 0.03 mm zeta 3 mm  # Table 3\\n} }"
    >>> print(rewrite_inputs(src, {("w", "z"): (0.041234, 2.5)}))
    textile t { genus w { stochastic z sigma 0.03 mm input 0.041234 mm zeta 3 mm input 2.5 mm  # Table 3
    } }

    Notes
    -----
    Linear in the length of the source.
    """
    return _edit_stochastic(text, values, stochastic_input_edits, inputs=True, arch=arch)


def rewrite_profile_inputs(text: str, profiles: dict, arch=None, per_line: int = 6) -> str:
    """Give ``profile`` statements the generator's input curves, keeping their target curves.

    Parameters
    ----------
    text : str
    profiles : dict
        ``(genus, variable) -> (phi, values)`` input curves in mm and model units, written over
        the genus period with explicit units, ``per_line`` points a line, after ``input`` on a
        line of its own below the statement's target values (an existing ``input`` is replaced).
    arch : Architecture, optional
        The model of ``text``: a genus with no ``profile`` statement of the variable (its curve
        came from ``section`` or the defaults) gets one, with the model's target curve written
        out and the input after it, as the last line of the genus block.  Without ``arch`` such
        a key is an error.

    Raises
    ------
    OptionError
        If a genus is not in the source, or a profile statement is missing and ``arch`` is None.

    Notes
    -----
    Linear in the length of the source and the number of points.
    """

    def write(text, genus, stmt, gname, v, phi, vals):
        if stmt is not None:
            indent = " " * (stmt.span.column - 1 + 2)
            given = _points_text(phi, vals, v, indent, "input ", per_line)
            return profile_input_edit(text, stmt, given), None
        if arch is None:
            raise OptionError(f"genus {gname!r} has no 'profile {v}' statement to give an input curve")
        indent = _block_indent(genus)
        target = _curve_text(arch.genus(gname).target_profile(v), v, indent, f"profile {v} ", per_line)
        given = _points_text(phi, vals, v, indent + "  ", "input ", per_line)
        note = f"# calibrated: the target {v} curve is the file's, the generator's input follows\n"
        return None, indent + note + indent + target + "\n" + indent + "  " + given

    return _edit_profiles(text, profiles, arch, per_line, write)


def before_after_table(result: CalibrationResult) -> str:
    """Markdown table: target, uncalibrated output, calibrated input and output per (genus, variable)."""
    h0 = result.history[0]
    rows = [
        "| genus | variable | target sigma | out sigma (before) | input sigma (calibrated) | "
        "out sigma (after) | target zeta | out zeta (before) | input zeta (calibrated) | out zeta (after) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k, (ts, tz) in result.targets.items():
        bs, bz = h0["outputs"][k]
        is_, iz = result.inputs[k]
        as_, az = result.outputs[k]
        rows.append(
            f"| {k[0]} | {k[1]} | {ts:.4g} | {bs:.4g} ({bs / ts - 1:+.1%}) | {is_:.4g} | "
            f"{as_:.4g} ({as_ / ts - 1:+.1%}) | {tz:.3g} | {bz:.3g} ({bz / tz - 1:+.1%}) | {iz:.3g} | "
            f"{az:.3g} ({az / tz - 1:+.1%}) |"
        )
    if result.curve_errors:
        rows += [
            "",
            "Systematic curves, max abs(output - target): xi and z in tow thicknesses, area and aspect "
            "relative to their mean, angle in degrees.",
            "",
            "| genus | variable | before | after | tolerance | input curve recalibrated |",
            "|---|---|---|---|---|---|",
        ]
        first = result.history[0].get("curve_errors", {})
        for k, c in result.curve_errors.items():
            b = first.get(k, float("nan"))
            tol = result.curve_tol.get(k[1], float("nan"))
            fmt = (lambda x: f"{x:.2f}°") if k[1] == "angle" else (lambda x: f"{x:.2%}")
            rows.append(
                f"| {k[0]} | {k[1]} | {fmt(b)} | {fmt(c)} | {fmt(tol)} | {'yes' if k in result.profiles else 'no'} |"
            )
    return "\n".join(rows) + "\n"
