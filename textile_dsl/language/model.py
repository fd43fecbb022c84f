"""The validated semantic model of a textile architecture (what a ``.tex`` file means).

The parser (:mod:`textile_dsl.language.parser`) turns source text into these pydantic
objects; the compiler (:mod:`textile_dsl.topology.compiler`) and the generator consume
them.  All lengths are in mm, angles in degrees and areas in mm^2 here,
whatever units the file used: conversion happens in the parser.

Names follow Rinaldi et al. (2012): a *genus* is a set of tows equivalent under
the textile's periodicity; each tow carries five section variables
``xi`` (in-plane transverse centroid deviation, the paper's xi), ``z``
(through-thickness centroid), ``area`` (A), ``aspect`` (ar = width/height) and
``angle`` (theta, rotation of the section about the tow axis).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable
from typing import Any, Literal, cast

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from textile_dsl.errors import SourceSpan

__all__ = [
    "VARIABLES",
    "Variable",
    "Profile",
    "Stochastic",
    "GenusOrigin",
    "Genus",
    "CrossingRule",
    "Correlation",
    "Architecture",
]

#: The five section variables of Eq. (3)/(4), in the paper's order.
VARIABLES: tuple[str, ...] = ("xi", "z", "area", "aspect", "angle")

Variable = Literal["xi", "z", "area", "aspect", "angle"]


#: marks a value that is not exactly of its field's type (then pydantic validates it)
_MISS: Any = object()
#: a field's copier: the value pydantic's validation would give for a value exactly of the field's
#: type (same numbers, fresh containers, the same nested model and span objects), else _MISS
_Copier = Callable[[Any], Any]


def _same(kind: type) -> _Copier:
    return lambda v: v if type(v) is kind else _MISS


def _copier(tp: Any) -> _Copier | None:
    """The copier of annotation ``tp``, or None when the fast path does not know the type."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return lambda v: v
    if tp in (float, int, str, bool):  # exactly the type: no bool for int, no np.float64 for float
        return _same(tp)
    if origin is Literal and all(type(a) is str for a in args):
        allowed = frozenset(args)
        return lambda v: v if type(v) is str and v in allowed else _MISS
    if origin in (typing.Union, types.UnionType) and len(args) == 2 and type(None) in args:
        inner = _copier(next(a for a in args if a is not type(None)))
        if inner is None:
            return None
        return lambda v: None if v is None else inner(v)
    if origin is list and len(args) == 1:
        item = _copier(args[0])
        if item is None:
            return None

        def copy_list(v: Any) -> Any:
            if type(v) is not list:
                return _MISS
            out = [item(x) for x in v]
            return _MISS if any(x is _MISS for x in out) else out

        return copy_list
    if origin is tuple and args and Ellipsis not in args:
        items = [_copier(a) for a in args]
        if any(c is None for c in items):
            return None

        def copy_tuple(v: Any) -> Any:
            if type(v) is not tuple or len(v) != len(items):
                return _MISS
            out = tuple(c(x) for c, x in zip(items, v))  # type: ignore[misc]
            return _MISS if any(x is _MISS for x in out) else out

        return copy_tuple
    if origin is dict and len(args) == 2:
        key, value = _copier(args[0]), _copier(args[1])
        if key is None or value is None:
            return None

        def copy_dict(v: Any) -> Any:
            if type(v) is not dict:
                return _MISS
            out = {key(k): value(x) for k, x in v.items()}
            return _MISS if _MISS in out or any(x is _MISS for x in out.values()) else out

        return copy_dict
    if isinstance(tp, type) and (issubclass(tp, BaseModel) or dataclasses.is_dataclass(tp)):
        return _same(tp)  # pydantic keeps an instance of a model or dataclass as it is
    return None


#: per model class, its fields' copiers, or None when the class always validates
_FAST: dict[type, dict[str, _Copier] | None] = {}


def _fast_plan(cls: type[_Node]) -> dict[str, _Copier] | None:
    """The fields' copiers of ``cls``; None when a field or validator needs pydantic's validation."""
    if cls in _FAST:
        return _FAST[cls]
    plan: dict[str, _Copier] | None = {}
    d = cls.__pydantic_decorators__
    validators = (d.validators, d.field_validators, d.root_validators, d.model_validators)
    if any(validators) or cls.__pydantic_post_init__:
        plan = None
    for name, info in cls.__pydantic_fields__.items():
        copier = _copier(info.annotation)
        if plan is None or copier is None or info.metadata or info.alias or info.validation_alias:
            plan = None
            break
        plan[name] = copier
    _FAST[cls] = plan
    return plan


class _BuiltSignature:
    """``Model.__signature__`` of a model whose schema is not built yet: built on first request.

    pydantic sets a model's field-based signature when it builds the schema; with ``defer_build``
    that is on first validation, so ``inspect.signature(Genus)`` would show ``(**data)`` before.
    """

    def __get__(self, obj: object, owner: type[BaseModel]) -> Any:
        if obj is not None:  # as pydantic's: the class has a signature, its instances do not
            raise AttributeError("__signature__")
        owner.model_rebuild()  # sets the class's own __signature__
        return owner.__dict__["__signature__"].__get__(None, owner)


class _Node(BaseModel):
    """The base of the model classes: pydantic models whose schemas are built on first need.

    Calling a model class with values that are exactly of its fields' types (``float`` for a float,
    lists of tuples of floats, model instances, ...) -- what the language's validation passes --
    sets them directly, with fresh containers, as pydantic's validation would give them; any other
    call (an ``int`` for a float, a missing or unknown field, a wrong type) is validated by pydantic,
    with its conversions and messages.  A command that loads a file and generates from it then
    never builds a pydantic schema (about 20 ms of start-up, issue 13); ``model_validate``,
    ``model_dump`` and nested dicts build them as before.
    """

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=False, extra="forbid", defer_build=True)
    #: where the construct was written (None for objects built in Python)
    span: SourceSpan | None = Field(default=None, exclude=True, repr=False)

    def __init__(self, /, **data: Any) -> None:
        values = _exact_values(type(self), data)
        if values is None:
            super().__init__(**data)
            return
        object.__setattr__(self, "__dict__", values)
        object.__setattr__(self, "__pydantic_fields_set__", {name for name in values if name in data})
        object.__setattr__(self, "__pydantic_extra__", None)
        object.__setattr__(self, "__pydantic_private__", None)

    # nested values are validated by pydantic-core itself, as for pydantic's own __init__
    __init__.__pydantic_base_init__ = True  # type: ignore[attr-defined]
    __signature__ = _BuiltSignature()


def _exact_values(cls: type[_Node], data: dict[str, Any]) -> dict[str, Any] | None:
    """The instance dict of ``cls(**data)`` when every value is exactly of its field's type, else None."""
    plan = _fast_plan(cls)
    if plan is None or not data.keys() <= plan.keys():
        return None
    values: dict[str, Any] = {}
    for name, copier in plan.items():
        if name in data:
            v = copier(data[name])
            if v is _MISS:
                return None
            values[name] = v
        else:
            info = cls.__pydantic_fields__[name]
            if info.is_required():
                return None
            values[name] = info.get_default(call_default_factory=True, validated_data=values)
    return values


class Profile(_Node):
    """A periodic systematic curve <v>_i of Eq. (3) over one reference period.

    ``points`` are (s, value) pairs, s in [0, period), strictly increasing; the
    curve is the periodic piecewise-linear interpolant through them.  A single
    point is a constant.
    """

    variable: Variable
    period: float
    points: list[tuple[float, float]]

    @classmethod
    def constant(cls, variable: str, value: float, period: float = 1.0) -> Profile:
        return cls(variable=cast(Variable, variable), period=period, points=[(0.0, float(value))])

    @property
    def is_constant(self) -> bool:
        return len(self.points) == 1 or len({v for _, v in self.points}) == 1

    def __call__(self, s: np.ndarray | float) -> np.ndarray:
        """Evaluate at along-tow coordinates ``s`` (mm, any real values; periodic)."""
        s = np.asarray(s, dtype=float)
        pts = np.asarray(self.points, dtype=float)
        if len(pts) == 1:
            return np.full(s.shape, pts[0, 1])
        xp = np.concatenate([pts[:, 0], [pts[0, 0] + self.period]])
        fp = np.concatenate([pts[:, 1], [pts[0, 1]]])
        return np.interp(np.mod(s - pts[0, 0], self.period) + pts[0, 0], xp, fp)

    def mean(self) -> float:
        """Period average of the interpolant (trapezoid rule, exact for linear pieces)."""
        pts = np.asarray(self.points, dtype=float)
        if len(pts) == 1:
            return float(pts[0, 1])
        xp = np.concatenate([pts[:, 0], [pts[0, 0] + self.period]])
        fp = np.concatenate([pts[:, 1], [pts[0, 1]]])
        return float(np.trapezoid(fp, xp) / self.period)


class Stochastic(_Node):
    """RMSD ``sigma`` and correlation length ``zeta`` (mm) of one variable's deviations (Table 3).

    ``sigma`` and ``zeta`` are the measured **targets** (what the output of the generator should
    show); ``input_sigma`` / ``input_zeta`` the values the generator is **given**, when the file
    states them (``sigma 0.034 mm input 0.041 mm``, written by ``calibrate``).  Without an input
    the generator is given the target (:attr:`generator_sigma`, :attr:`generator_zeta`).
    """

    variable: Variable
    sigma: float = 0.0
    zeta: float = 1.0
    input_sigma: float | None = None
    input_zeta: float | None = None

    @property
    def generator_sigma(self) -> float:
        """The sigma the generator draws with: the input, or the target when there is none."""
        return self.sigma if self.input_sigma is None else self.input_sigma

    @property
    def generator_zeta(self) -> float:
        """The zeta the generator draws with: the input, or the target when there is none."""
        return self.zeta if self.input_zeta is None else self.input_zeta


class GenusOrigin(_Node):
    """Where a genus came from when the file did not write it out as one plain block.

    Recorded in :attr:`Genus.origin` (excluded from serialisation: it is provenance for
    messages and ``explain``, not part of the architecture's meaning).

    * ``like``: the template genus of ``genus NAME like BASE { ... }``; ``overrides`` lists what
      the block gives in place of the template's statements (``"direction"``, ``"section area"``,
      ``"profile z"``, ...), in the order written;
    * ``shared``: every genus declared by one shared block ``genus a, b, c { ... }``;
    * ``alternate_of``, ``variant``, ``variants``: the genus whose ``alternate [...]`` statement
      made this one; it holds block ``variant`` (0-based) of ``variants``, i.e. the tows
      k = variants * j + variant of that genus;
    * ``ply``: the ply of ``ply NAME use ...`` the genus comes from, ``ply_source`` that ply's file
      or bundled name.
    """

    like: str | None = None
    overrides: list[str] = Field(default_factory=list)
    shared: list[str] = Field(default_factory=list)
    alternate_of: str | None = None
    variant: int | None = None
    variants: int | None = None
    ply: str | None = None
    ply_source: str | None = None


class Genus(_Node):
    """A tow genus: tows equivalent to one another in the repeating structure.

    Geometry of tow k of the genus (k an integer lattice index):

    * nominal direction ``d`` at ``direction`` degrees from +x;
    * nominal transverse position along the genus' rho-axis
      ``rho_k = offset + k * spacing`` (mm);
    * along-tow phase ``phase + k * shift`` (mm), or ``phases[k mod tows]`` when
      explicit phases are given: the tow's profiles are evaluated at
      ``s - phase_k`` where ``s`` is the along-tow coordinate.
    """

    def tow_phase(self, k: np.ndarray | int) -> np.ndarray:
        """Along-tow phase (mm) of the tows with lattice indices ``k``."""
        k = np.asarray(k)
        if self.phases is not None:
            return np.asarray(self.phases, dtype=float)[np.mod(k, len(self.phases))]
        return self.phase + k * self.shift

    name: str
    direction: float  # degrees from +x, normalised to (-90, 90]
    tows: int  # tows per unit cell, across the direction
    spacing: float  # mm, transverse distance between successive tows
    offset: float = 0.0  # mm, transverse position of tow k = 0
    period: float  # mm, period of the systematic variation along the tow
    phase: float = 0.0  # mm, along-tow phase of tow k = 0
    shift: float = 0.0  # mm, phase shift between successive tows
    #: optional explicit along-tow phases (mm) of the tows of one cell, tow k gets
    #: ``phases[k mod tows]`` (replaces phase + k*shift; for irregular patterns such as 4-end satins)
    phases: list[float] | None = None
    #: the generator's systematic curves, one per VARIABLE (parser fills defaults)
    profiles: dict[str, Profile]
    #: the measured target curves where the file gives the generator a different input curve
    #: (``profile z [...] input [...]``); a variable not here has target = input
    target_profiles: dict[str, Profile] = Field(default_factory=dict)
    stochastic: dict[str, Stochastic] = Field(default_factory=dict)  # missing -> deterministic
    #: provenance (templates, shared blocks, alternate, plies); None for a plain block
    origin: GenusOrigin | None = Field(default=None, exclude=True, repr=False)
    #: what the language derived for this genus (levels, z path, phases, sections), for ``explain``
    notes: list[str] = Field(default_factory=list, exclude=True, repr=False)

    def profile(self, variable: str) -> Profile:
        """The generator's (input) systematic curve of ``variable``."""
        return self.profiles[variable]

    def target_profile(self, variable: str) -> Profile:
        """The measured target curve of ``variable`` (the input curve when the file gives no other)."""
        return self.target_profiles.get(variable) or self.profiles[variable]

    def sigma(self, variable: str) -> float:
        """The sigma the generator draws ``variable`` with (its input; 0 when deterministic)."""
        st = self.stochastic.get(variable)
        return 0.0 if st is None else st.generator_sigma

    def zeta(self, variable: str) -> float:
        """The zeta (mm) the generator draws ``variable`` with (its input)."""
        st = self.stochastic.get(variable)
        return 1.0 if st is None else st.generator_zeta

    def target_sigma(self, variable: str) -> float:
        """The measured target sigma of ``variable`` (0 when deterministic)."""
        st = self.stochastic.get(variable)
        return 0.0 if st is None else st.sigma

    def target_zeta(self, variable: str) -> float:
        """The measured target zeta (mm) of ``variable``."""
        st = self.stochastic.get(variable)
        return 1.0 if st is None else st.zeta


class CrossingRule(_Node):
    """z-ordering between the tows of genus ``a`` and genus ``b`` (Eq. 1).

    ``table[i % R][j % C]`` is +1 when tow i of ``a`` is over tow j of ``b``
    and -1 when under (i, j are the tows' lattice indices).  A blanket rule
    (``a over b``) is a 1x1 table.  ``pattern`` records the named pattern the
    table came from, if any (e.g. ``"twill 2/2"``), for messages and export.
    """

    a: str
    b: str
    table: list[list[int]]
    pattern: str | None = None
    #: where a derived rule came from (a layer stack, a depth table), for ``explain``
    note: str | None = Field(default=None, exclude=True, repr=False)

    def relation(self, i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray:
        t = np.asarray(self.table, dtype=np.int8)
        return t[np.mod(i, t.shape[0]), np.mod(j, t.shape[1])]


class Correlation(_Node):
    """Cross-correlation of ``variable`` deviations between crossing tows of genera a and b.

    Used by the "cross-correlated" procedure: at each crossover the deviations of
    the tow of ``b`` are correlated with coefficient ``coefficient`` with those of
    the tow of ``a`` (``a`` leads, as in Blacklock et al. 2012's causal hierarchy).
    """

    a: str
    b: str
    variable: Variable = "z"
    coefficient: float


class Architecture(_Node):
    """A whole textile: unit cell, genera, crossing rules and correlations."""

    name: str
    cell: tuple[float, float]  # (lambda_x, lambda_y), mm
    thickness: float  # nominal thickness, mm
    genera: list[Genus]
    crossings: list[CrossingRule] = Field(default_factory=list)
    correlations: list[Correlation] = Field(default_factory=list)
    #: whether the thickness was derived (the file gives none), for ``explain``
    thickness_derived: bool = Field(default=False, exclude=True, repr=False)
    source_file: str | None = Field(default=None, exclude=True)
    source_text: str | None = Field(default=None, exclude=True, repr=False)
    #: the file's 'material' blocks (a MaterialSet, issue 11), None when it gives none
    materials: Any = Field(default=None, exclude=True, repr=False)

    def genus(self, name: str) -> Genus:
        for g in self.genera:
            if g.name == name:
                return g
        raise KeyError(name)

    @property
    def genus_names(self) -> list[str]:
        return [g.name for g in self.genera]

    def crossing_rule(self, a: str, b: str) -> tuple[CrossingRule, bool] | None:
        """The rule between genera a and b and whether it is stated as (b, a)."""
        for r in self.crossings:
            if r.a == a and r.b == b:
                return r, False
            if r.a == b and r.b == a:
                return r, True
        return None
