"""Checks of the per-variable statements of a genus: ``section`` values, ``profile`` and ``stochastic``.

Examples
--------
>>> from textile_dsl.language.parser import parse_architecture
>>> g = parse_architecture('''textile t { cell 4 x 4; thickness 0.3
...   genus w { direction x; tows 2; section area 0.1 aspect 8
...             profile z [0: 0.05, 2: -0.05]; stochastic z sigma 0.01 zeta 2 }
...   genus f { direction y; tows 2; section area 0.1 aspect 8 }
...   crossings w/f pattern plain }''').genus("w")
>>> g.profiles["z"].points, g.stochastic["z"].sigma
([(0.0, 0.05), (2.0, -0.05)], 0.01)
"""

from __future__ import annotations

from typing import Any, cast

from textile_dsl.language import ast
from textile_dsl.language.model import Profile, Stochastic, Variable
from textile_dsl.language.units import LENGTH, VARIABLE_DIMENSION
from textile_dsl.language.validate.context import CheckContext, fmt_number, is_multiple

__all__ = [
    "MAX_PROFILE_POINTS",
    "check_profile",
    "check_profile_pair",
    "check_section_value",
    "check_stochastic",
]

#: Most points in one profile.
MAX_PROFILE_POINTS = 100_000


def check_section_value(ctx: CheckContext, var: str, q: ast.Quantity) -> float | None:
    """The value of ``section area|aspect|angle`` (area and aspect must be positive)."""
    dim = VARIABLE_DIMENSION[var]
    label = {"area": "area", "aspect": "aspect ratio", "angle": "angle"}[var]
    if var in ("area", "aspect"):
        return ctx.positive(q, dim, label)
    return ctx.value(q, dim, label)


def _profile_period(
    ctx: CheckContext, gname: str, st: ast.ProfileStmt, genus_period: float | None
) -> float | None:
    """The profile's own period (it must divide the genus period), else the genus period."""
    var = st.variable.text
    period = genus_period
    if st.period is not None:
        period = ctx.positive(st.period, LENGTH, f"profile {var} period")
        if period is not None and genus_period is not None:
            ok, n = is_multiple(genus_period, period)
            if not ok or n < 1:
                ctx.error(
                    f"profile {var} period {fmt_number(period)} mm does not divide the period of genus "
                    f"'{gname}' ({fmt_number(genus_period)} mm)",
                    st.period.span,
                    "a profile's own period must fit a whole number of times into the genus period",
                )
    return period


def _profile_points(
    ctx: CheckContext, st: ast.ProfileStmt, period: float, label: str = ""
) -> list[tuple[float | None, float | None]]:
    """The (s, value) points of a tabulated profile; positions in [0, period), increasing."""
    var = st.variable.text
    tag = label
    dim = VARIABLE_DIMENSION[var]
    label = f"profile {var}{tag} value"
    assert st.points is not None
    pts: list[tuple[float | None, float | None]] = []
    prev = None
    for pt in st.points:
        s = ctx.value(pt.s, LENGTH, "profile position")
        v = ctx.value(pt.value, dim, label)
        if s is not None:
            if s < 0 or s >= period * (1 - 1e-12):
                ctx.error(
                    f"profile {var}{tag} point at {pt.s.text} lies outside its period [0, {fmt_number(period)}) mm",
                    pt.s.span,
                    "positions s run over one period: 0 <= s < period",
                )
            elif prev is not None and s <= prev[0]:
                what = "repeats" if s == prev[0] else "is not after"
                ctx.error(
                    f"profile {var}{tag} point at {pt.s.text} {what} the previous point ({prev[1]})",
                    pt.s.span,
                    "list the points in increasing order of s, each position once",
                )
            else:
                prev = (s, pt.s.text)
        if v is not None and var in ("area", "aspect") and v <= 0:
            ctx.error(f"{var} must be positive, not {pt.value.text}", pt.value.span)
        pts.append((s, v))
    return pts


def _curve(ctx: CheckContext, st: ast.ProfileStmt, period: float, label: str = "") -> Profile | None:
    """The curve of ``st`` (its points or constant) over ``period``."""
    var = st.variable.text
    dim = VARIABLE_DIMENSION[var]
    nerr = len(ctx.errors)
    variable = cast(Variable, var)
    if st.constant is not None:
        v = ctx.value(st.constant, dim, f"profile {var}{label} value")
        if v is not None and var in ("area", "aspect") and v <= 0:
            ctx.error(f"{var} must be positive, not {st.constant.text}", st.constant.span)
        if len(ctx.errors) > nerr or v is None:
            return None
        return Profile(variable=variable, period=period, points=[(0.0, v)], span=st.span)
    assert st.points is not None
    if len(st.points) > MAX_PROFILE_POINTS:
        ctx.error(
            f"profile {var}{label} has {len(st.points)} points (the limit is {MAX_PROFILE_POINTS})", st.span
        )
        return None
    pts = _profile_points(ctx, st, period, label)
    if len(ctx.errors) > nerr:
        return None
    return Profile(
        variable=variable, period=period, points=cast(list[tuple[float, float]], pts), span=st.span
    )


def check_profile(
    ctx: CheckContext, gname: str, st: ast.ProfileStmt, genus_period: float | None
) -> Profile | None:
    """A ``profile`` statement's target curve as a :class:`Profile`, or None after recording errors."""
    period = _profile_period(ctx, gname, st, genus_period)
    if period is None:
        return None
    return _curve(ctx, st, period)


def check_profile_pair(
    ctx: CheckContext, gname: str, st: ast.ProfileStmt, genus_period: float | None
) -> tuple[Profile | None, Profile | None]:
    """The target curve and the generator's input curve (None when not written) of a ``profile``.

    The input curve (``profile z [...] input [...]``) is checked as the target is: same period,
    positions in ``[0, period)`` increasing, the variable's dimension, positive area/aspect.

    Examples
    --------
    >>> from textile_dsl.language.parser import parse_architecture
    >>> g = parse_architecture('''textile t { cell 4 x 4; thickness 0.3
    ...   genus w { direction x; tows 2; section area 0.1 aspect 8
    ...             profile z [0: 0.05, 2: -0.05] input [0: 0.04, 2: -0.06] }
    ...   genus f { direction y; tows 2; section area 0.1 aspect 8 }
    ...   crossings w/f pattern plain }''').genus("w")
    >>> g.target_profile("z").points, g.profile("z").points
    ([(0.0, 0.05), (2.0, -0.05)], [(0.0, 0.04), (2.0, -0.06)])
    """
    period = _profile_period(ctx, gname, st, genus_period)
    if period is None:
        return None, None
    target = _curve(ctx, st, period)
    if st.input is None:
        return target, None
    shadow = ast.replace(st, points=st.input.points, constant=st.input.constant, input=None)
    given = _curve(ctx, shadow, period, " input")
    if given is not None:
        given.span = st.input.span
    return target, given


def check_stochastic(ctx: CheckContext, gname: str, st: ast.StochasticStmt) -> Stochastic | None:
    """A ``stochastic VAR sigma S [input SI] zeta Z [input ZI]`` statement.

    Both targets are required (sigma >= 0, zeta > 0); each may carry the generator's input value
    after ``input``, with the same dimension and bounds (and an input sigma > 0 when its target is).
    """
    var = st.variable.text
    nerr = len(ctx.errors)
    seen: dict[Any, Any] = {}
    got: dict[str, float | None] = {}
    for it in st.items:
        key = it.key.text
        if not ctx.once(seen, key, it, f"'{key}' in stochastic {var}"):
            continue
        got[key] = _stochastic_value(ctx, var, key, it.value, "")
        if it.input is not None:
            given = _stochastic_value(ctx, var, key, it.input, "input ")
            got["input_" + key] = given
            target = got[key]
            if key == "sigma" and target is not None and given is not None and target > 0 and given == 0:
                ctx.error(
                    f"the input sigma of {var} is 0 but its target is {it.value.text}",
                    it.input.span,
                    "a generator given sigma 0 draws no deviations; leave 'input' out to give it the target",
                )
    for key in ("sigma", "zeta"):
        if key not in seen:
            ctx.error(
                f"stochastic {var} of genus '{gname}' has no '{key}'",
                st.span,
                f"write 'stochastic {var} sigma S zeta Z' (Table 3 of the paper gives both)",
            )
    if len(ctx.errors) > nerr:
        return None
    sigma, zeta = got["sigma"], got["zeta"]
    assert sigma is not None and zeta is not None
    return Stochastic(
        variable=cast(Variable, var),
        sigma=sigma,
        zeta=zeta,
        input_sigma=got.get("input_sigma"),
        input_zeta=got.get("input_zeta"),
        span=st.span,
    )


def _stochastic_value(ctx: CheckContext, var: str, key: str, q: ast.Quantity, what: str) -> float | None:
    """One sigma or zeta value (a target, or an input when ``what`` is ``"input "``), checked."""
    if key == "sigma":
        v = ctx.value(q, VARIABLE_DIMENSION[var], f"{what}sigma of {var}")
        if v is not None and v < 0:
            ctx.error(
                f"{what}sigma must be >= 0, not {q.text}",
                q.span,
                "sigma is the RMS deviation of the variable",
            )
        return v
    v = ctx.value(q, LENGTH, f"{what}zeta of {var}")
    if v is not None and v <= 0:
        ctx.error(
            f"{what}zeta must be > 0, not {q.text}",
            q.span,
            "zeta is the correlation length along the tow (mm)",
        )
    return v
