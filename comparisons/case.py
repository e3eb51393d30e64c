"""The column case: one granular column for both engines, its defaults, constants and scales.

A case is TOML-style sections. The column case owns ``column, domain, base, gate, output``
(:data:`SHARED`, the one set of defaults) and validates them once, here; each engine adds its
own sections: ``material`` and ``solver`` for the MPM, ``dem`` for the LIGGGHTS grains
(:data:`ENGINE_SECTIONS`). Of ``[solver]`` a DEM run reads only the run control of
:data:`RUN_KEYS` (the simulated time after release and the threads, which become MPI ranks),
checked here too; the rest of ``[material]`` and ``[solver]`` is the MPM's, checked by
:mod:`mpm.config` when the MPM runs, and never seen by the DEM path.

:func:`column_case` resolves a dict into a :class:`ColumnCase`; :func:`mpm_sections` and
:func:`dem_sections` give each engine its input (``comparisons.engines`` builds the engine
configurations from them). Errors are :class:`CaseError`: one line ``section.key: what is
allowed (got value)``.

The engines are usable alone (``python -m mpm``, ``python -m dem_reference``), so each keeps
its standalone defaults and its standard gravity; ``tests/test_case.py`` checks that they are
the ones written here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# the one error of a case value, ``section.key: what is allowed (got value)``, the MPM's too
from mpm.config import CaseError

#: Standard gravity [m s^-2], along -y: the time scale tau = sqrt(H0 / g) of the laws and
#: of every nondimensional axis (the engines use the same value, tests/test_case.py).
GRAVITY = 9.81
GEOMETRIES = ("plane", "axisym")
BASES = ("no-slip", "coulomb", "free-slip")
GATES = ("instant", "closed", "lift")
ENGINES = ("mpm", "dem")
OBSTACLE_FRICTIONS = ("frictionless", "coulomb", "no-slip")

#: Sections of the column case and their defaults (None: derived by the engine from the
#: column, e.g. a domain with room for the runout, the series interval tau / 20).
SHARED: dict[str, dict[str, Any]] = {
    "column": {"geometry": "plane", "aspect": 0.7, "width": 0.2},
    "domain": {"length": None, "height": None, "cells_per_width": 20, "cell_size": None,
               "particles_per_cell": 2},
    "base": {"condition": "no-slip", "friction": 0.0},
    "gate": {"mode": "instant", "lift_speed": 1.0},
    "output": {"series_dt": None, "snapshots": 10, "vtk": False, "checkpoint_every": None,
               "checkpoint_wall_s": None},
    # a rigid wall across the runout, its face ``distance`` m beyond the gate (None: none)
    "obstacle": {"distance": None, "height": "full", "friction": "frictionless",
                 "coefficient": 0.0},
}
#: The sections each engine reads besides :data:`SHARED`.
ENGINE_SECTIONS = {"mpm": ("material", "solver"), "dem": ("dem",)}
#: ``[solver]`` keys that are run control for both engines (None / 1: the engine's default).
RUN_KEYS = {"t_end": None, "threads": 1}


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _rule(kind: str, lo=None, hi=None):
    """A check of one value: returns what is allowed when ``value`` is not, else None."""
    def check(value):
        if value is None and kind in ("positive?", "count?"):
            return None
        if kind == "bool":
            return None if isinstance(value, bool) else "must be true or false"
        if kind.startswith("positive"):
            return None if _number(value) and value > 0 else "must be a positive number"
        if kind.startswith("count"):
            ok = isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi
            return None if ok else f"must be an integer from {lo} to {hi}"
        if kind == "metres?":
            return None if value is None or (_number(value) and value >= 0) else \
                "must be a number of metres >= 0 (absent: no obstacle)"
        if kind == "height":
            return None if value == "full" or (_number(value) and value > 0) else \
                'must be "full" or a positive number of metres'
        if kind == "range":
            return None if _number(value) and lo <= value <= hi else f"must be in [{lo}, {hi}]"
        return None if value in lo else f"must be one of {', '.join(lo)}"
    return check


_RULES = {
    "column": {"geometry": _rule("choice", GEOMETRIES), "aspect": _rule("positive"),
               "width": _rule("positive")},
    "domain": {"length": _rule("positive?"), "height": _rule("positive?"),
               "cells_per_width": _rule("count", 1, 1_000_000), "cell_size": _rule("positive?"),
               "particles_per_cell": _rule("count", 1, 6)},
    "base": {"condition": _rule("choice", BASES), "friction": _rule("range", 0.0, 10.0)},
    "gate": {"mode": _rule("choice", GATES), "lift_speed": _rule("positive")},
    "output": {"series_dt": _rule("positive?"), "snapshots": _rule("count", 0, 10_000),
               "vtk": _rule("bool"), "checkpoint_every": _rule("count?", 0, 10**9),
               "checkpoint_wall_s": _rule("positive?")},
    "solver": {"t_end": _rule("positive?"), "threads": _rule("count", 1, 256)},
    "obstacle": {"distance": _rule("metres?"), "height": _rule("height"),
                 "friction": _rule("choice", OBSTACLE_FRICTIONS),
                 "coefficient": _rule("range", 0.0, 10.0)},
}


def _check(section: str, key: str, value) -> None:
    problem = _RULES[section][key](value)
    if problem:
        raise CaseError(f"{section}.{key}", f"{problem} (got {value!r})")


def time_scale(H0, g=GRAVITY) -> float:
    """The collapse time scale tau = sqrt(H0 / g) [s].

    The one zero-gravity rule of the harness: without gravity there is no collapse and no
    time scale, so g <= 0 (or H0 <= 0) is a ValueError naming it; a run that records no
    usable g is put on the axes of :data:`GRAVITY` (:attr:`comparisons.rundirs.Run.gravity`).

    References
    ----------
    Lube et al. (2004, 2005): t / sqrt(H0 / g) collapses the front curves of every aspect ratio.
    """
    for name, value in (("H0", H0), ("g", g)):
        if not (_number(value) or isinstance(value, np.floating)) or not 0 < value < math.inf:
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return math.sqrt(float(H0) / float(g))


@dataclass(frozen=True)
class ColumnCase:
    """A resolved column case: the shared sections with every default filled in, and each
    engine's own sections as given (checked by that engine when it runs)."""

    column: dict = field(default_factory=lambda: dict(SHARED["column"]))
    domain: dict = field(default_factory=lambda: dict(SHARED["domain"]))
    base: dict = field(default_factory=lambda: dict(SHARED["base"]))
    gate: dict = field(default_factory=lambda: dict(SHARED["gate"]))
    output: dict = field(default_factory=lambda: dict(SHARED["output"]))
    obstacle: dict = field(default_factory=lambda: dict(SHARED["obstacle"]))
    material: dict = field(default_factory=dict)
    solver: dict = field(default_factory=dict)
    dem: dict = field(default_factory=dict)
    preset: str | None = None

    @property
    def geometry(self) -> str:
        return self.column["geometry"]

    @property
    def aspect(self) -> float:
        return self.column["aspect"]

    @property
    def width(self) -> float:
        """L0 [m]."""
        return self.column["width"]

    @property
    def height(self) -> float:
        """H0 = a L0 [m]."""
        return self.aspect * self.width

    @property
    def tau(self) -> float:
        """sqrt(H0 / g) of the requested column [s] (:func:`time_scale`)."""
        return time_scale(self.height)

    @property
    def t_end(self) -> float | None:
        return self.solver.get("t_end")

    @property
    def threads(self) -> int:
        return self.solver.get("threads", RUN_KEYS["threads"])


def column_case(data: dict, *, base: dict | None = None, preset: str | None = None) -> ColumnCase:
    """Resolve ``{section: {key: value}}`` into a :class:`ColumnCase` (CaseError on a bad value).

    ``base`` gives other defaults for the shared sections (a preset's column, domain, base
    and gate); the case's own values are laid over them. Unknown sections and unknown keys of
    the shared sections are errors; the engine sections are taken as given.
    """
    allowed = list(SHARED) + [s for names in ENGINE_SECTIONS.values() for s in names]
    resolved = {name: dict(defaults) for name, defaults in SHARED.items()}
    for name, values in (base or {}).items():
        resolved[name].update(values)
    engine = {name: {} for names in ENGINE_SECTIONS.values() for name in names}
    for section, values in data.items():
        if section == "preset":
            preset = values if preset is None else preset
            continue
        if section not in allowed:
            raise CaseError(section, f"unknown section (allowed: {', '.join(allowed)})")
        if not isinstance(values, dict):
            raise CaseError(section, "must be a table of keys")
        if section in engine:
            engine[section] = dict(values)
            continue
        for key, value in values.items():
            if key not in SHARED[section]:
                raise CaseError(f"{section}.{key}", f"unknown key (allowed: {', '.join(SHARED[section])})")
            resolved[section][key] = _coerce(key, value)
    for section, values in resolved.items():
        for key, value in values.items():
            _check(section, key, value)
    for key in RUN_KEYS:
        if key in engine["solver"]:
            _check("solver", key, engine["solver"][key])
    if resolved["base"]["condition"] == "coulomb" and resolved["base"]["friction"] <= 0.0:
        raise CaseError("base.friction", "must be > 0 for a coulomb base (use free-slip for 0)")
    _check_obstacle(resolved["obstacle"])
    return ColumnCase(**resolved, **engine, preset=preset)


def _check_obstacle(ob: dict) -> None:
    """The obstacle's keys together: a coefficient belongs to a coulomb face only, and keys
    without a ``distance`` describe no obstacle at all."""
    if ob["friction"] == "coulomb" and ob["coefficient"] <= 0.0:
        raise CaseError("obstacle.coefficient", "must be > 0 for a coulomb face (use "
                        "frictionless for 0)")
    if ob["friction"] != "coulomb" and ob["coefficient"] != 0.0:
        raise CaseError("obstacle.coefficient", f'is read only with friction = "coulomb" (got '
                        f'{ob["coefficient"]!r} with friction = {ob["friction"]!r})')
    if ob["distance"] is None and dict(ob) != SHARED["obstacle"]:
        raise CaseError("obstacle.distance", "is required: the other [obstacle] keys describe a "
                        "wall whose place is not given")


_COUNTS = {"cells_per_width", "particles_per_cell", "snapshots", "checkpoint_every"}


def _coerce(key: str, value):
    """TOML writes 1 for 1.0: an int where a number of metres or seconds is meant is a float."""
    if isinstance(value, int) and not isinstance(value, bool) and key not in _COUNTS:
        return float(value)
    return value


def mpm_sections(case: ColumnCase) -> dict:
    """The MPM's input: the resolved shared sections and its ``[material]`` and ``[solver]``."""
    data = {name: dict(getattr(case, name)) for name in SHARED}
    for name in ENGINE_SECTIONS["mpm"]:
        if getattr(case, name):
            data[name] = dict(getattr(case, name))
    return data


#: DEM snapshots per sqrt(H0 / g) when ``[dem] dump_interval`` is not set: enough for the
#: front series to resolve the stop time.
DEM_DUMPS_PER_TAU = 5


def dem_sections(case: ColumnCase, grains_across: int) -> dict:
    """The DEM's input for the same column: ``column``, ``base``, ``gate``, ``domain`` (its
    length when the case sets one) and ``[dem]``.

    Defaults the ``[dem]`` section does not set: the grain diameter (``grains_across`` grains
    across L0), the snapshot interval (``output.series_dt`` when the case sets it, else
    :data:`DEM_DUMPS_PER_TAU` per sqrt(H0/g)), and, when the
    case sets ``solver.t_end``, the longest collapse ``t_max`` (with ``t_min`` lowered to it if
    needed).
    """
    dem = dict(case.dem)
    L0, tau = case.width, case.tau
    dem.setdefault("diameter", L0 / grains_across)
    if case.output.get("series_dt") is not None:   # the series interval of both engines
        dem.setdefault("dump_interval", case.output["series_dt"])
    dem.setdefault("dump_interval", float(f"{tau / DEM_DUMPS_PER_TAU:.2g}"))
    if case.t_end is not None and "t_max" not in dem:
        dem["t_max"] = case.t_end
        if "t_min" not in dem and case.t_end < 2.0 * tau:
            dem["t_min"] = case.t_end
    base = {"condition": case.base["condition"]}
    if base["condition"] == "coulomb":
        base["friction"] = case.base["friction"]
    sections = {
        "column": {"geometry": case.geometry, "aspect": case.aspect, "width": L0},
        "base": base,
        "gate": {"mode": case.gate["mode"]},
        "dem": dem,
    }
    if case.gate["mode"] == "lift":
        sections["gate"]["lift_speed"] = case.gate["lift_speed"]
    if case.domain["length"] is not None:
        sections["domain"] = {"length": case.domain["length"]}
    return sections


def axes_gravity(g) -> float:
    """The g of a run's nondimensional axes: its own when it records a usable one (finite,
    > 0), else :data:`GRAVITY` (a DEM run, or a zero-gravity check that has no collapse)."""
    try:
        g = float(g)
    except (TypeError, ValueError):
        return GRAVITY
    return g if math.isfinite(g) and g > 0 else GRAVITY
