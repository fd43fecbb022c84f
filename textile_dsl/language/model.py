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

    ``defer_build``: a command whose file's validated model comes from the per-user cache
    (:func:`~textile_dsl.language.grammar_cache.cached_architecture`) unpickles it and never builds a
    pydantic schema (about 20 ms of start-up, issue 13); the first construction or validation of a
    class builds its schema as before.
    """

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=False, extra="forbid", defer_build=True)
    #: where the construct was written (None for objects built in Python)
    span: SourceSpan | None = Field(default=None, exclude=True, repr=False)

    __signature__ = _BuiltSignature()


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
