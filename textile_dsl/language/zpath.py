"""Derived nominal geometry: layer levels and z paths from the crossing tables (issue 10).

A genus without ``profile z`` whose tows interlace gets its systematic z curve from the
topology: at every crossing with a tow of another genus it clears that tow's top (``over``) or
its bottom (``under``) by its ``clearance``, and between crossings it follows a path *shape*:

``plateau``
    held flat across the crossing tow's footprint along the tow, linear ramps between.  At right
    angles the footprint is ``w_H / 2``, and a plateau takes at most :data:`PLATEAU_CAP` of the
    distance to a neighbouring crossing at a different level.  At a bias crossing (angle
    ``theta``) the footprint is ``w_H / (2 sin theta)`` (capped alike) plus its shear across the
    own width, ``(w_G / 2) |cot theta|``, which is added where the neighbouring footprints leave
    room for a ramp between them, as far as that ramp stays within :data:`BIAS_RAMP_MAX_DEG`;
    where they overlap, the capped plateaus stay.
``smooth``
    a cosine (half-sine) ramp between successive crossing levels, flat where they are equal.

Against a tow with a fixed z (written, or a layer level) the bound is the partner's surface:
``z >= z_H + h_H / 2 + h_G / 2 + c``.  Two derived genera meet at the mid-plane of their levels
(0 for both): each keeps ``h / 2 + c / 2`` from it, so neither bound depends on the other's path
and the derivation needs no iteration.  Every constraint of a tow is collected at its local
along-tow coordinate; bounds at one point combine (highest lower bound, lowest upper bound) and
the path goes through the lower bound, the upper bound, or midway when both exist.

The tows of a genus share one profile, shifted by their phases: when the file gives no
``phase``/``shift``/``phases``, the phases are chosen so that every tow follows the path of
tow 0 (a constant ``shift`` if one fits, else explicit ``phases``); when it gives them, the
tows must agree under them.  Crossing points are those of the nominal centrelines (a constant
``xi`` is included; a varying ``xi`` is not followed).

Sections normal to the tow (:func:`normal_sections`): the ``area``/``aspect`` of a derived genus
describe its section normal to the tow axis; the generator slices tows in the grid plane
(vertically), where an inclined tow of normal height ``h`` is ``h / cos(phi)`` high, so the
profiles handed on are ``A / cos(phi)`` and ``ar cos(phi)`` (the width is unchanged).

Layer stacks (:func:`layer_levels`): the levels of straight layers listed top first, stacked
without overlap: each layer's nominal height, the gap between neighbours (the larger of the
stated gap and what derived tows passing between them need), centred on z = 0.

Examples
--------
>>> from textile_dsl.language.parser import parse_architecture
>>> arch = parse_architecture('''textile t { cell 4 x 4
...   genus w { direction x; tows 2; section area 0.12 aspect 10 }
...   genus f { direction y; tows 2; section area 0.12 aspect 10 }
...   crossings w/f pattern plain }''')
>>> [round(v, 4) for _, v in arch.genus("w").profile("z").points]
[0.0618, -0.0618, -0.0618, 0.0618]
>>> round(arch.thickness, 4)
0.2472
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from textile_dsl.geometry import ellipse_height, ellipse_width, genus_frame
from textile_dsl.language.model import CrossingRule, Genus, Profile

__all__ = [
    "PATH_SHAPES",
    "PLATEAU_CAP",
    "BIAS_RAMP_MAX_DEG",
    "SMOOTH_STEPS",
    "MAX_CONSTRAINTS",
    "PathSpec",
    "PathProblem",
    "DerivedPath",
    "nominal_height",
    "derive_paths",
    "layer_levels",
    "layer_gap_needs",
    "normal_sections",
    "path_extent",
]

#: The path shapes a ``path`` statement may name.
PATH_SHAPES = ("plateau", "smooth")
#: Largest fraction of the distance to a neighbouring crossing at another level that a plateau
#: half-length may take (ours: leaves at least 30 % of each interval for the ramp).
PLATEAU_CAP = 0.35
#: Steepest ramp (degrees) that widening a plateau across a bias crossing's sheared footprint may
#: leave to the next level (ours: grid-plane sections there are at most sqrt(2) times the normal
#: height).  Right-angle crossings have no shear and are never widened.
BIAS_RAMP_MAX_DEG = 45.0
#: Points per interval of a ``smooth`` path (the cosine ramp is tabulated, then interpolated).
SMOOTH_STEPS = 8
#: Most crossing constraints gathered for one genus (refused beyond: the tables are too fine).
MAX_CONSTRAINTS = 200_000
#: Tolerance (mm) within which two crossings of a tow are at the same along-tow point, and two
#: paths of tows agree.
_S_TOL = 1e-6
_Z_TOL = 1e-9
#: |cos| of the crossing angle below which a crossing counts as one at right angles (no shear).
_COS_TOL = 1e-12


@dataclass(frozen=True)
class PathSpec:
    """How the z path of one derived genus is drawn."""

    shape: str = "plateau"
    clearance: float = 0.0


@dataclass
class PathProblem:
    """Why a path cannot be derived: the message, and the genus it concerns."""

    genus: str
    message: str
    hint: str | None = None


@dataclass
class DerivedPath:
    """The derived z profile of a genus, and the phases it chose (None: the file's)."""

    z: Profile
    phase: float | None = None
    shift: float | None = None
    phases: list[float] | None = None
    nodes: list[tuple[float, float]] = field(default_factory=list)


def nominal_height(g: Genus) -> float:
    """Nominal section height (mm): the ellipse of the period means of area and aspect."""
    return float(ellipse_height(g.profile("area").mean(), g.profile("aspect").mean()))


def _nominal_width(g: Genus) -> float:
    return float(ellipse_width(g.profile("area").mean(), g.profile("aspect").mean()))


@dataclass
class _Bound:
    s: float  # absolute along-tow coordinate of the crossing on the derived tow
    lo: float
    hi: float
    half: float  # plateau half-length: the crossing tow's footprint along the tow
    partner: str  # "genus k" of the partner tow
    xy: tuple[float, float]
    genus: str = ""  # the partner's genus
    shear: float = 0.0  # the part of ``half`` due to the crossing angle (0 at right angles)


def _rule_sign(rules: list[CrossingRule], a: str, b: str):
    for r in rules:
        if r.a == a and r.b == b:
            return r, 1
        if r.a == b and r.b == a:
            return r, -1
    return None, 0


def _tow_bounds(
    g: Genus,
    k: int,
    genera: dict[str, Genus],
    rules: list[CrossingRule],
    derived: dict[str, PathSpec],
    spec: PathSpec,
    s0: float,
) -> list[_Bound]:
    """Bounds on tow ``k`` of ``g`` from every crossing with s in [s0, s0 + period)."""
    fg = genus_frame(g.direction)
    rho = g.offset + k * g.spacing
    h_g, w_g = nominal_height(g), _nominal_width(g)
    xi_g = g.profile("xi").points[0][1] if g.profile("xi").is_constant else 0.0
    out: list[_Bound] = []
    for other in genera.values():
        if other.name == g.name:
            continue
        rule, sign = _rule_sign(rules, g.name, other.name)
        if rule is None:
            continue
        fo = genus_frame(other.direction)
        dn = float(fg.d @ fo.n)
        if abs(dn) < 1e-12:
            continue  # parallel: stacked, not crossing
        nn = float(fg.n @ fo.n)
        xi_o = other.profile("xi").points[0][1] if other.profile("xi").is_constant else 0.0
        # s at which tow j of `other` crosses: (off_o + xi_o + j sp_o - (rho + xi_g) nn) / dn
        base = (other.offset + xi_o - (rho + xi_g) * nn) / dn
        step = other.spacing / dn
        j_a = (s0 - base) / step
        j_b = (s0 + g.period - base) / step
        j_lo, j_hi = math.ceil(min(j_a, j_b) - 1e-9), math.floor(max(j_a, j_b) + 1e-9)
        if j_hi - j_lo > MAX_CONSTRAINTS:
            raise ValueError(f"too many crossings along genus '{g.name}'")
        w_o = _nominal_width(other)
        sin = abs(dn)
        cos = abs(float(fg.d @ fo.d))
        half = (0.5 * w_o + 0.5 * w_g * cos) / sin
        # the footprint's shear across the own width; exactly 0 at right angles (those keep the
        # plateau they always had, to the last bit)
        shear = 0.5 * w_g * cos / sin if cos > _COS_TOL else 0.0
        fixed = other.name not in derived
        for j in range(j_lo, j_hi + 1):
            s = base + j * step
            if not (s0 - 1e-9 <= s < s0 + g.period - 1e-9):
                continue
            rel = int(rule.relation(k, j) if sign > 0 else -rule.relation(j, k))
            p = s * fg.d + (rho + xi_g) * fg.n
            if fixed:
                s_o = float(p @ fo.d) - float(other.tow_phase(j))
                z_o = float(other.profile("z")(s_o))
                h_at = float(ellipse_height(other.profile("area")(s_o), other.profile("aspect")(s_o)))
                reach = 0.5 * h_at + 0.5 * h_g + spec.clearance
            else:
                z_o = 0.0
                reach = 0.5 * h_g + 0.5 * spec.clearance
            lo, hi = (z_o + reach, math.inf) if rel > 0 else (-math.inf, z_o - reach)
            out.append(
                _Bound(s, lo, hi, half, f"{other.name} {j}", (float(p[0]), float(p[1])), other.name, shear)
            )
    return out


@dataclass
class _Node:
    s: float
    lo: float
    hi: float
    half: float
    partners: list[str]
    xy: tuple[float, float]
    lo_from: str = ""
    hi_from: str = ""
    #: (footprint half-length, its shear) of every partner with a sheared (bias) footprint
    bias: list[tuple[float, float]] = field(default_factory=list)

    @property
    def value(self) -> float:
        if math.isinf(self.lo):
            return self.hi
        if math.isinf(self.hi):
            return self.lo
        return 0.5 * (self.lo + self.hi)


def _nodes(bounds: list[_Bound], s0: float) -> list[_Node]:
    """Bounds merged per along-tow point, in local coordinates s - s0, sorted."""
    bounds = sorted(bounds, key=lambda b: b.s)
    nodes: list[_Node] = []
    for b in bounds:
        u = b.s - s0
        if nodes and abs(u - nodes[-1].s) <= _S_TOL:
            n = nodes[-1]
            if b.lo > n.lo:
                n.lo, n.lo_from = b.lo, b.genus
            if b.hi < n.hi:
                n.hi, n.hi_from = b.hi, b.genus
            n.half = max(n.half, b.half)
            n.partners.append(b.partner)
            if b.shear > 0:
                n.bias.append((b.half, b.shear))
        else:
            nodes.append(
                _Node(
                    u,
                    b.lo,
                    b.hi,
                    b.half,
                    [b.partner],
                    b.xy,
                    b.genus if b.lo > -math.inf else "",
                    b.genus if b.hi < math.inf else "",
                    [(b.half, b.shear)] if b.shear > 0 else [],
                )
            )
    return nodes


def _same(a: list[_Node], b: list[_Node], tol: float = _S_TOL) -> bool:
    return len(a) == len(b) and all(
        abs(x.s - y.s) <= tol and abs(x.value - y.value) <= _Z_TOL for x, y in zip(a, b)
    )


def _rotate(nodes: list[_Node], du: float, period: float) -> list[_Node]:
    """The nodes moved by -du along the tow (mod period), sorted."""
    out = [_Node((n.s - du) % period, n.lo, n.hi, n.half, n.partners, n.xy, bias=n.bias) for n in nodes]
    for n in out:
        if n.s > period - _S_TOL:
            n.s -= period
        if abs(n.s) <= _S_TOL:
            n.s = 0.0
    return sorted(out, key=lambda n: n.s)


def _plateau_sides(n: _Node, nxt: _Node, gap: float) -> tuple[float, float]:
    """Half-lengths of the plateaus of ``n`` (towards ``nxt``) and of ``nxt`` (towards ``n``),
    ``gap`` apart along the tow.

    At one level each takes at most half the gap.  Between levels each is its footprint capped at
    :data:`PLATEAU_CAP` of the gap (as at right angles, where a footprint is the crossing tow's half
    width); a bias footprint's shear, ``(w / 2) |cot theta|`` (``w`` the own width, ``theta`` the
    crossing angle), is added on top of the capped part when the two footprints leave a ramp
    between them, as far as that ramp stays within :data:`BIAS_RAMP_MAX_DEG`.  Where the two
    footprints overlap no ramp can pass between them and the capped plateaus stay.
    """
    if abs(nxt.value - n.value) <= _Z_TOL:
        return min(n.half, 0.5 * gap), min(nxt.half, 0.5 * gap)
    cap = PLATEAU_CAP * gap
    base = [min(n.half, cap), min(nxt.half, cap)]
    if not (n.bias or nxt.bias) or n.half + nxt.half > gap:
        return base[0], base[1]
    # the capped centreline footprint plus the whole shear, per bias partner; the widest wins
    ext = [
        max([0.0] + [min(h - r, cap) + r - b for h, r in node.bias])
        for node, b in ((n, base[0]), (nxt, base[1]))
    ]
    ramp = abs(nxt.value - n.value) / math.tan(math.radians(BIAS_RAMP_MAX_DEG))
    room, want = gap - base[0] - base[1] - ramp, ext[0] + ext[1]
    if want > max(room, 0.0):  # the ramp would be steeper than allowed: the plateaus share what it leaves
        f = max(room, 0.0) / want
        ext = [e * f for e in ext]
    return base[0] + ext[0], base[1] + ext[1]


def _plateau_points(nodes: list[_Node], period: float) -> list[tuple[float, float]]:
    m = len(nodes)
    right: list[float] = [0.0] * m
    left: list[float] = [0.0] * m
    for i, n in enumerate(nodes):
        nxt = nodes[(i + 1) % m]
        gap = (nxt.s - n.s) % period or period
        right[i], left[(i + 1) % m] = _plateau_sides(n, nxt, gap)
    pts: list[tuple[float, float]] = []
    for i, n in enumerate(nodes):
        pts.append((n.s - left[i], n.value))
        pts.append((n.s + right[i], n.value))
    return pts


def _smooth_points(nodes: list[_Node], period: float) -> list[tuple[float, float]]:
    m = len(nodes)
    pts: list[tuple[float, float]] = []
    t = np.arange(SMOOTH_STEPS) / SMOOTH_STEPS
    for i, n in enumerate(nodes):
        nxt = nodes[(i + 1) % m]
        gap = (nxt.s - n.s) % period or period
        if abs(nxt.value - n.value) <= _Z_TOL:
            pts.append((n.s, n.value))
            continue
        ramp = n.value + (nxt.value - n.value) * 0.5 * (1.0 - np.cos(np.pi * t))
        pts.extend((float(n.s + gap * q), float(v)) for q, v in zip(t, ramp))
    return pts


def _profile(points: list[tuple[float, float]], period: float) -> Profile:
    """A periodic profile from points at any s (wrapped into [0, period), duplicates dropped)."""
    wrapped = sorted(((s % period, v) for s, v in points), key=lambda p: p[0])
    out: list[tuple[float, float]] = []
    for s, v in wrapped:
        if s >= period - 1e-12:
            s = 0.0
        if out and abs(s - out[-1][0]) <= 1e-12:
            continue
        out.append((float(s), float(v)))
    out.sort(key=lambda p: p[0])
    if len({v for _, v in out}) == 1:
        return Profile(variable="z", period=period, points=[(0.0, out[0][1])])
    # inner points of a flat run carry nothing: keep the first and last point of each run
    n = len(out)
    keep = [not (out[i - 1][1] == out[i][1] == out[(i + 1) % n][1]) for i in range(n)]
    return Profile(variable="z", period=period, points=[p for p, k in zip(out, keep) if k])


def _fmt(x: float) -> str:
    return f"{x:.4f}".rstrip("0").rstrip(".") if x else "0"


def _fmt_small(x: float) -> str:
    """A length that may be far below 0.1 µm (a shortfall): four places, or two significant figures."""
    return _fmt(x) if abs(x) >= 5e-4 else f"{x:.2g}"


def _fmt_up(x: float) -> str:
    """``x`` rounded up to four places: a bound that, written back into the file, is enough."""
    return _fmt(math.ceil(x * 1e4 - 1e-9) / 1e4)


def derive_paths(
    genera: dict[str, Genus],
    rules: list[CrossingRule],
    derived: dict[str, PathSpec],
    *,
    free_phases: set[str] | frozenset[str] = frozenset(),
    thickness: float | None = None,
) -> tuple[dict[str, DerivedPath], list[PathProblem]]:
    """The z paths of the ``derived`` genera (their crossing partners' z must be final).

    Parameters
    ----------
    genera : dict
        Every genus by name; the derived ones' own z profile is ignored.
    rules : list of CrossingRule
    derived : dict
        The genera to derive, with their :class:`PathSpec`.
    free_phases : set of str
        Derived genera whose file gave no phase, shift or phases: the derivation chooses them.
    thickness : float, optional
        The file's thickness: a path must keep its tow within ``[-t/2, t/2]``.

    Returns
    -------
    (dict, list)
        The :class:`DerivedPath` of each genus that could be derived, and the problems of the others.

    Notes
    -----
    O(tows x crossings per period) per genus, plus O(tows x nodes^2) for the phase search.
    """
    out: dict[str, DerivedPath] = {}
    problems: list[PathProblem] = []
    for name, spec in derived.items():
        g = genera[name]
        P = g.period
        tol = _S_TOL * max(1.0, P)  # phases and periods are written to ~7 significant digits
        free = name in free_phases
        per_tow: list[list[_Node]] = []
        bad: PathProblem | None = None
        ks = list(range(g.tows + 1)) if free else list(range(g.tows))
        phase_of = {k: (0.0 if free else float(g.tow_phase(k))) for k in ks}
        for k in ks:
            try:
                bounds = _tow_bounds(g, k, genera, rules, derived, spec, phase_of[k])
            except ValueError as exc:
                bad = PathProblem(name, str(exc), "use coarser crossing tables or a shorter period")
                break
            nodes = _nodes(bounds, phase_of[k])
            h = nominal_height(g)
            for n in nodes:
                if n.lo > n.hi + _Z_TOL:
                    bad = PathProblem(
                        name,
                        f"the derived z path of genus '{name}' cannot pass tow {k} of '{name}' between "
                        f"{', '.join(n.partners)} near ({_fmt(n.xy[0])}, {_fmt(n.xy[1])}) mm: it must be above "
                        f"{_fmt(n.lo)} mm and below {_fmt(n.hi)} mm, short by {_fmt_small(n.lo - n.hi)} mm",
                        "leave room between the tows it passes (a layer 'gap', thinner tows) "
                        "or change its crossing table",
                    )
                    break
                if thickness is not None and abs(n.value) + 0.5 * h > 0.5 * thickness + _Z_TOL:
                    bad = PathProblem(
                        name,
                        f"the derived z path of genus '{name}' cannot clear {', '.join(n.partners)} "
                        f"near ({_fmt(n.xy[0])}, {_fmt(n.xy[1])}) mm within the thickness "
                        f"{_fmt(thickness)} mm: tow {k} reaches z = {_fmt(n.value + math.copysign(0.5 * h, n.value))}"
                        f" mm, {_fmt_small(abs(n.value) + 0.5 * h - 0.5 * thickness)} mm outside",
                        f"make the thickness at least {_fmt_up(2 * (abs(n.value) + 0.5 * h))} mm, "
                        "or leave it out to have it derived",
                    )
                    break
            if bad is not None:
                break
            if not nodes:
                bad = PathProblem(
                    name,
                    f"genus '{name}' has no 'profile z' and crosses no tow it is ordered with, "
                    "so no z path can be derived",
                    "give it a 'profile z' (or remove its 'path')",
                )
                break
            per_tow.append(nodes)
        if bad is not None:
            problems.append(bad)
            continue
        base = per_tow[0]
        result = DerivedPath(z=Profile.constant("z", 0.0, P))
        if free:
            shifts: list[float] = []
            for k, nodes in enumerate(per_tow):
                du = _find_shift(base, nodes, P, tol)
                if du is None:
                    bad = PathProblem(
                        name,
                        f"the tows of genus '{name}' do not follow one z path: tow {k}'s crossings are not "
                        f"a shift of tow 0's along the tow",
                        "split the genus into genera whose tows repeat one another, or write its 'profile z'",
                    )
                    break
                shifts.append(du)
            if bad is None:
                step = shifts[1] if len(shifts) > 1 else 0.0
                uniform = all(
                    abs(((shifts[k] - k * step + 0.5 * P) % P) - 0.5 * P) <= tol for k in range(len(shifts))
                )
                if uniform:
                    result.phase, result.shift = 0.0, float(step)
                    if abs(step - P) <= tol or abs(step) <= tol:
                        result.shift = 0.0
                elif abs(((shifts[g.tows]) + 0.5 * P) % P - 0.5 * P) <= tol:
                    result.phases = [float(d) for d in shifts[: g.tows]]
                else:
                    bad = PathProblem(
                        name,
                        f"the tows of genus '{name}' follow one z path, but not with phases that repeat "
                        "with the unit cell",
                        "write the genus' phases, or its 'profile z'",
                    )
        else:
            for k, nodes in enumerate(per_tow):
                if not _same(base, nodes, tol):
                    where = next(
                        (
                            n
                            for x, n in zip(base, nodes)
                            if abs(x.s - n.s) > tol or abs(x.value - n.value) > _Z_TOL
                        ),
                        nodes[0] if nodes else base[0],
                    )
                    bad = PathProblem(
                        name,
                        f"the tows of genus '{name}' do not follow one z path with the phases the file "
                        f"gives: tow {k} differs from tow 0 near ({_fmt(where.xy[0])}, {_fmt(where.xy[1])}) mm",
                        "leave out 'phase', 'shift' and 'phases' so that the compiler chooses them, "
                        "or write the genus' 'profile z'",
                    )
                    break
        if bad is not None:
            problems.append(bad)
            continue
        pts = _plateau_points(base, P) if spec.shape == "plateau" else _smooth_points(base, P)
        result.z = _profile(pts, P)
        result.nodes = [(n.s, n.value) for n in base]
        out[name] = result
    return out, problems


def _find_shift(base: list[_Node], nodes: list[_Node], period: float, tol: float) -> float | None:
    """The along-tow shift du with ``nodes`` == ``base`` moved by du, the smallest in [0, period)."""
    if len(base) != len(nodes):
        return None
    cands = sorted({(n.s - base[0].s) % period for n in nodes})
    for du in cands:
        if abs(du - period) <= _S_TOL:
            du = 0.0
        if _same(base, _rotate(nodes, du, period), tol):
            return float(du)
    return None


def layer_gap_needs(
    genera: dict[str, Genus],
    rules: list[CrossingRule],
    derived: dict[str, PathSpec],
    layers: list[str],
) -> list[float]:
    """Extra gap (mm) each pair of neighbouring layers needs for the derived tows passing between.

    With the layers at their current levels, a derived tow that must be under layer ``i`` and over
    layer ``j > i`` at one point but cannot be is short by ``lo - hi``; the gap just above layer
    ``j`` grows by the largest such shortfall.

    Notes
    -----
    O(derived tows x crossings per period).
    """
    index = {n: i for i, n in enumerate(layers)}
    needs = [0.0] * max(0, len(layers) - 1)
    for name, spec in derived.items():
        g = genera[name]
        for k in range(g.tows):
            s0 = float(g.tow_phase(k))
            for n in _nodes(_tow_bounds(g, k, genera, rules, derived, spec, s0), s0):
                i, j = index.get(n.hi_from), index.get(n.lo_from)
                if i is None or j is None or j <= i or n.lo <= n.hi + _Z_TOL:
                    continue
                needs[j - 1] = max(needs[j - 1], n.lo - n.hi)
    return needs


def layer_levels(heights: list[float], gaps: list[float]) -> list[float]:
    """Centre levels of a stack listed top first, touching neighbours ``gaps`` apart, centred on 0.

    Examples
    --------
    >>> [round(z, 12) for z in layer_levels([0.2, 0.2], [0.1])]
    [0.15, -0.15]
    """
    total = sum(heights) + sum(gaps)
    z = 0.5 * total
    out = []
    for i, h in enumerate(heights):
        if i:
            z -= gaps[i - 1]
        out.append(z - 0.5 * h)
        z -= h
    return out


def path_extent(genera: list[Genus]) -> float:
    """Thickness that holds every nominal tow symmetrically about z = 0: ``2 max |z(s) +- h(s)/2|``,
    ``h`` the section height at the same ``s`` (evaluated at every breakpoint of z, area, aspect).

    Notes
    -----
    O(profile points) per genus.
    """
    reach = 0.0
    for g in genera:
        z, area, aspect = g.profile("z"), g.profile("area"), g.profile("aspect")
        s = np.array([p[0] for p in z.points + area.points + aspect.points])
        h = ellipse_height(area(s), aspect(s))
        reach = max(reach, float(np.max(np.abs(z(s)) + 0.5 * h)))
    return 2.0 * reach


def normal_sections(g: Genus, z: Profile, *, flat_at: Sequence[float] = ()) -> tuple[Profile, Profile]:
    """Grid-plane ``area`` and ``aspect`` profiles of a genus whose written ones are normal sections.

    On each straight piece of the z path of inclination ``phi`` the vertical section is
    ``1 / cos(phi)`` times higher than the normal one, as wide: ``A / cos``, ``ar cos``.  The values
    are tabulated at the path's breakpoints (flat neighbours: the normal section) and a tenth of the
    way into each inclined piece from both ends, so a steep leg keeps its real thickness.

    Notes
    -----
    O(points of the z, area and aspect profiles).
    """
    P = g.period
    pts = z.points
    area, aspect = g.profile("area"), g.profile("aspect")
    if len(pts) == 1:
        return area, aspect
    s = np.array([p[0] for p in pts] + [pts[0][0] + P])
    v = np.array([p[1] for p in pts] + [pts[0][1]])
    slope = np.diff(v) / np.diff(s)
    if not np.any(slope):
        return area, aspect
    cos_seg = 1.0 / np.sqrt(1.0 + slope**2)
    at = [float(x) for x in s[:-1]]
    fac = [1.0] * len(at)
    for i in range(len(slope)):
        if slope[i] == 0:
            continue
        L = s[i + 1] - s[i]
        for q in (0.1 * L, 0.9 * L):
            at.append(float(s[i] + q))
            fac.append(1.0 / float(cos_seg[i]))
    # neighbours of a breakpoint: the flatter piece decides (a plateau end keeps the normal section);
    # at a crossing (``flat_at``) the path is level, whatever its tabulated neighbours
    for i in range(len(pts)):
        left, right = cos_seg[i - 1], cos_seg[i]
        fac[i] = 1.0 / float(max(left, right))
        if any(abs(((pts[i][0] - f + 0.5 * P) % P) - 0.5 * P) <= 1e-9 for f in flat_at):
            fac[i] = 1.0
    ap = area.period if area.period == P else None
    extra = [p[0] for p in area.points + aspect.points] if ap is not None else []
    for x in extra:
        if all(abs(x - y) > 1e-9 for y in at):
            at.append(float(x))
            fac.append(_factor_at(x, s, cos_seg))
    order = np.argsort(np.mod(at, P), kind="stable")
    su = [float(np.mod(at[i], P)) for i in order]
    fu = [fac[i] for i in order]
    a_pts = [(x, float(area(x)) * f) for x, f in zip(su, fu)]
    r_pts = [(x, float(aspect(x)) / f) for x, f in zip(su, fu)]
    return (
        Profile(variable="area", period=P, points=_dedupe(a_pts)),
        Profile(variable="aspect", period=P, points=_dedupe(r_pts)),
    )


def _factor_at(x: float, s: np.ndarray, cos_seg: np.ndarray) -> float:
    i = int(np.searchsorted(s, x % (s[-1] - s[0] + s[0]), side="right") - 1) % len(cos_seg)
    return 1.0 / float(cos_seg[i])


def _dedupe(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for s, v in pts:
        if out and abs(s - out[-1][0]) <= 1e-12:
            continue
        out.append((s, v))
    return out
