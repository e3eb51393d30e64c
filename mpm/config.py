"""One case, one file: the MPM case as frozen dataclasses, read from TOML and validated.

A case file has the sections ``column, material, domain, base, gate, solver, output``; every
key is optional (the defaults below), an unknown section or key is an error naming it, and an
out-of-range value is an error naming the key and what is allowed. The resolved case (with
every default filled in) is written back as ``run.json`` by :mod:`mpm.run`.

Units are SI: metres, seconds, kilograms, pascals.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from .rest import REST_TOLERANCE, REST_WINDOW

GEOMETRIES = ("plane", "axisym")
MODELS = ("mu_i", "drucker_prager", "elastic", "nonlocal")
#: The nonlocal model's fluidity equations (``material.nonlocal_form``; mpm/src/fluidity.h).
NONLOCAL_FORMS = ("steady", "dynamic")
#: The layer-depth friction's forms (``material.depth_friction``; mpm/src/constitutive.h 9.).
DEPTH_FRICTIONS = ("off", "shift", "floor")
#: Where the dilatant mu(I)'s dilation goes (``material.dilatancy_volume``; constitutive.h 8.).
DILATANCY_VOLUMES = ("plastic", "state")
BASES = ("no-slip", "coulomb", "free-slip")
GATES = ("instant", "closed", "lift")
SHAPES = ("linear", "quadratic", "gimp", "cpdi")
#: ``material.yield_shape``: the deviatoric section of the frictional yield surface
#: (mpm/src/constitutive.h 6.): the circle (the same tau / p on every stress path) or the
#: Mohr-Coulomb section through the simple-shear value.
YIELD_SHAPES = ("circle", "mohr_coulomb")
CPDI_MAX_ASPECT = 4.0   # solver.cpdi_max_aspect: the CPDI domain bound (mpm/src/shape.h)
TRANSFERS = ("apic", "flip")
STEP_ORDERS = ("usl", "musl", "usf")
PRESSURES = ("particle", "linear")
INITIAL_STRESSES = ("zero", "geostatic")
OBSTACLE_FRICTIONS = ("frictionless", "coulomb", "no-slip")
#: g [m s^-2] along -y unless solver.gravity says otherwise (the harness's and the DEM's too,
#: tests/test_case.py).
STANDARD_GRAVITY = 9.81


class CaseError(ValueError):
    """A case value that is not allowed; ``key`` names it as ``section.key``."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


def _positive(key, value, allow_none=False):
    if value is None and allow_none:
        return
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
        raise CaseError(key, f"must be a positive number (got {value!r})")


def _in_range(key, value, lo, hi, lo_open=False, hi_open=False):
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise CaseError(key, f"must be a number (got {value!r})")
    if value < lo or value > hi or (lo_open and value == lo) or (hi_open and value == hi):
        lb, hb = ("(" if lo_open else "["), (")" if hi_open else "]")
        raise CaseError(key, f"must be in {lb}{lo}, {hi}{hb} (got {value!r})")


def _choice(key, value, allowed):
    if value not in allowed:
        raise CaseError(key, f"must be one of {', '.join(allowed)} (got {value!r})")


@dataclass(frozen=True)
class Column:
    """The granular column: ``width`` L0 from the symmetry wall (or the axis), height a L0."""

    geometry: str = "plane"
    aspect: float = 0.7
    width: float = 0.2

    def validate(self):
        _choice("column.geometry", self.geometry, GEOMETRIES)
        _positive("column.aspect", self.aspect)
        _positive("column.width", self.width)

    @property
    def height(self) -> float:
        return self.aspect * self.width


@dataclass(frozen=True)
class Material:
    """Bulk material. The mu(I) defaults are Dunatunga & Kamrin (2015) [V, docs/references.md]."""

    model: str = "mu_i"
    density: float = 1500.0
    youngs_modulus: float = 2.0e7
    poisson_ratio: float = 0.42
    mu_s: float = 0.3819
    mu_2: float = 0.6435
    xi: float = 11.233
    critical_density: float = 1485.0
    friction: float = 0.3819
    cohesion: float = 0.0
    grain_diameter: float = 5.0e-4
    """d [m], the grain size the material stands for: the nonlocal model's length (``model =
    "nonlocal"``: the cooperativity length is A d / sqrt(c(mu))) and the window of the
    harness's grain-scale front (comparisons/profiles.py ``grain_front``, for every model).
    The default is the d that the default ``xi`` = I_0 / (d sqrt(rho_s)) stands for
    (I_0 = 0.279, rho_s = 2450 kg/m3: Dunatunga & Kamrin 2015's glass beads); with
    ``from = "calibration"`` the calibrated grains' d, or ``diameter``."""
    nonlocal_amplitude: float = 0.48
    """A, the nonlocal amplitude: Henann & Kamrin (2013)'s fit for glass beads (with mu_s =
    0.3819, b = 0.9377); a published value, not a measurement of this project's grains."""
    nonlocal_form: str = "steady"
    """The nonlocal model's fluidity equation (``model = "nonlocal"``): ``steady`` (Henann &
    Kamrin 2013's steady equation, zero flux on every boundary) or ``dynamic`` (the dynamic
    equation of Henann & Kamrin 2014 in its quasi-static limit, which keeps the arrested
    state g = 0, with g = 0 on a no-slip base: a layer thinner than h_stop stops, h_stop / d
    = pi A / (2 sqrt(tan(theta) - mu_s)); mpm/src/fluidity.h)."""
    yield_shape: str = "circle"
    """The deviatoric section of the yield surface of ``mu_i`` and ``drucker_prager``:
    ``circle`` (the tensorial mu(I) of Jop et al. 2006: tau / p <= mu on every stress path)
    or ``mohr_coulomb`` (mu scaled by the Lode-angle factor of a Mohr-Coulomb material whose
    sin(phi) is mu_s, so that simple shear, where the chute flows measure mu, is unchanged:
    x1 in shear, x1.39 in triaxial compression, x0.99 in extension at mu_s = 0.50;
    mpm/src/constitutive.h 6.)."""
    mu_start: float | None = None
    """The hysteretic mu(I) (``model = "mu_i"``; None: off): the friction a particle at rest
    must exceed to start flowing, Pouliquen (1999)'s tan(theta_start), in [mu_floor, mu_2].
    A particle is at rest from the start and again after an elastic step, and moving after a
    plastic or stress-free one (mpm/src/constitutive.h 7.; the law of Edwards et al. 2019 in
    the limit of a flat intermediate branch). For the default DEM grains, settled 20 d and
    30 d layers start at 0.549 +- 0.003, 10 d at 0.595 and 40 d at 0.515: it falls with depth
    (dem_reference/data/README.md)."""
    mu_floor: float | None = None
    """With ``mu_start``: the lowest friction of a flowing particle, max(mu(I), mu_floor)
    (Edwards et al. 2019's mu(I_beta)), in [mu_s, mu_start]; None: mu_s (no floor)."""
    dilatancy: float | None = None
    """K, the dilatant mu(I)'s coefficient (``model = "mu_i"``; None: off): the friction is
    mu(I) + K (phi - phi_eq(I)) and the plastic flow dilates at tan(psi) = K (phi - phi_eq(I))
    per unit shear (Roux & Radjai 1998; Pailha & Pouliquen 2009, who used K = 4.09 for glass
    beads), phi = rho / grain_density, phi_eq(I) = dilatancy_phi_c - dilatancy_phi_slope I
    (mpm/src/constitutive.h 8.). The stress-free switch is then ``loose_fraction``, not
    ``critical_density``. Not measured for the DEM grains: their settled packing's shear
    transient gives 2-8 (dem_reference/data/README.md)."""
    grain_density: float = 2450.0
    """rho_s [kg/m3], the grains' own density: phi = rho / rho_s in the dilatant mu(I), and
    I_0 = xi d sqrt(rho_s) with ``grain_diameter``. The default is Dunatunga & Kamrin
    (2015)'s glass beads; with ``from = "calibration"`` the calibrated grains'."""
    dilatancy_phi_c: float | None = None
    """phi_c of phi_eq(I) = phi_c - b I (the dilatant mu(I)); None: critical_density /
    grain_density. With ``from = "calibration"`` the steady flows' fit."""
    dilatancy_phi_slope: float | None = None
    """b of phi_eq(I) = phi_c - b I (the dilatant mu(I); required with it). With ``from =
    "calibration"`` the steady flows' fit."""
    loose_fraction: float | None = None
    """The volume fraction below which the dilatant mu(I) is stress-free (required with it;
    it replaces critical_density there, since a dilatant packing flows connected below phi_c):
    with ``from = "calibration"`` the loosest steady flow of the calibration."""
    dilatancy_volume: str = "plastic"
    """Where the dilatant mu(I)'s dilation goes: ``plastic``, into the continuum's volume
    (phi = rho / rho_s; the pressure takes the elastic response to it; stress-free below
    ``loose_fraction``); ``state``, into a memory of the packing carried by each particle
    (phi starts at density / grain_density, the settled packing, and relaxes as the dilation
    would move it), while the continuum stays isochoric and stress-free below
    critical_density as in the plain mu(I) (constitutive.h 8.)."""
    dilatancy_contracts: bool = True
    """The dilatant mu(I) on the loose side: True, Roux & Radjai's law on both sides (a
    packing looser than phi_eq(I) is weaker by K (phi_eq - phi) and compacts under shear);
    False, only a denser packing departs from mu(I) (stronger and dilating), a looser one
    follows the plain mu(I) without volume change (constitutive.h 8.)."""
    depth_friction: str = "off"
    """The layer-depth friction (``model = "mu_i"``, without the hysteretic or dilatant
    options): with dmu = depth_friction_rise exp(-h / (depth_friction_length d)), h the depth
    of the material at the particle's x above the base, ``shift`` raises mu_s and mu_2 by dmu
    and ``floor`` makes the friction max(mu(I), mu_s + dmu) (Pouliquen & Forterre 2002's
    static branch under the dynamic one); either way a layer of depth h stops at Pouliquen
    (1999)'s tan theta_stop(h) (mpm/src/constitutive.h 9., mpm/src/depth.c). ``off``: none.
    A phenomenological law: a layer's depth, not a local state, sets it."""
    depth_friction_rise: float | None = None
    """tan_2 - tan_1 of the h_stop law (required with depth_friction; with ``from =
    "calibration"`` the grains' h_stop fit)."""
    depth_friction_length: float | None = None
    """L of the h_stop law, in grain diameters d = grain_diameter (required with
    depth_friction; with ``from = "calibration"`` the grains' h_stop fit)."""
    calibration: str | None = None
    """The DEM calibration the numbers came from (``from``, see mpm/calibration.py), or None."""

    def validate(self):
        _choice("material.model", self.model, MODELS)
        _choice("material.yield_shape", self.yield_shape, YIELD_SHAPES)
        _choice("material.nonlocal_form", self.nonlocal_form, NONLOCAL_FORMS)
        if self.yield_shape == "mohr_coulomb":
            if self.model not in ("mu_i", "drucker_prager"):
                raise CaseError("material.yield_shape", "'mohr_coulomb' applies to the mu_i and "
                                f"drucker_prager models (got model {self.model!r}); use 'circle'")
            mu = self.mu_s if self.model == "mu_i" else self.friction
            if not mu < 1.0:
                key = "material.mu_s" if self.model == "mu_i" else "material.friction"
                raise CaseError(key, "must be below 1 with yield_shape 'mohr_coulomb' (it is "
                                f"sin(phi) there; got {mu!r})")
        if self.calibration is not None and not isinstance(self.calibration, str):
            raise CaseError("material.calibration", f"must be a string (got {self.calibration!r})")
        _positive("material.density", self.density)
        _positive("material.youngs_modulus", self.youngs_modulus)
        _in_range("material.poisson_ratio", self.poisson_ratio, -1.0, 0.5, True, True)
        _in_range("material.mu_s", self.mu_s, 0.0, 10.0)
        _in_range("material.mu_2", self.mu_2, self.mu_s, 10.0)
        _positive("material.xi", self.xi)
        _in_range("material.critical_density", self.critical_density, 0.0, self.density)
        _in_range("material.friction", self.friction, 0.0, 10.0)
        _in_range("material.cohesion", self.cohesion, 0.0, 1e12)
        _positive("material.grain_diameter", self.grain_diameter)
        _in_range("material.nonlocal_amplitude", self.nonlocal_amplitude, 0.0, 100.0)
        self._validate_hysteresis()
        self._validate_dilatancy()
        self._validate_depth_friction()

    def _validate_depth_friction(self):
        keys = ("depth_friction_rise", "depth_friction_length")
        _choice("material.depth_friction", self.depth_friction, DEPTH_FRICTIONS)
        if self.depth_friction == "off":
            for key in keys:
                if getattr(self, key) is not None:
                    raise CaseError(f"material.{key}", "applies only with material.depth_friction "
                                    "'shift' or 'floor'; set it or remove this key")
            return
        if self.model != "mu_i" or self.hysteretic or self.dilatancy is not None:
            raise CaseError("material.depth_friction", "applies to the plain mu_i model (not "
                            "nonlocal, hysteretic or dilatant); remove it or the other option")
        for key in keys:
            if getattr(self, key) is None:
                raise CaseError(f"material.{key}", "is required with material.depth_friction "
                                '(the h_stop law; from = "calibration" sets it)')
        _in_range("material.depth_friction_rise", self.depth_friction_rise, 0.0, 10.0)
        _in_range("material.depth_friction_length", self.depth_friction_length, 0.0, 1e3, True)

    def _validate_dilatancy(self):
        _positive("material.grain_density", self.grain_density)
        keys = ("dilatancy_phi_c", "dilatancy_phi_slope", "loose_fraction")
        if not isinstance(self.dilatancy_contracts, bool):
            raise CaseError("material.dilatancy_contracts", "must be true or false (got "
                            f"{self.dilatancy_contracts!r})")
        if self.dilatancy is None:
            for key in keys:
                if getattr(self, key) is not None:
                    raise CaseError(f"material.{key}", "applies only with material.dilatancy "
                                    "(the dilatant mu(I)); set dilatancy or remove it")
            for key, default in (("dilatancy_volume", "plastic"), ("dilatancy_contracts", True)):
                if getattr(self, key) != default:
                    raise CaseError(f"material.{key}", "applies only with material.dilatancy "
                                    "(the dilatant mu(I)); set dilatancy or remove it")
            return
        if self.model != "mu_i":
            raise CaseError("material.dilatancy", "applies to the mu_i model (got model "
                            f"{self.model!r}); remove it or use model 'mu_i'")
        if self.hysteretic:
            raise CaseError("material.dilatancy", "does not combine with the hysteretic mu(I) "
                            "(material.mu_start); remove one of them")
        _in_range("material.dilatancy", self.dilatancy, 0.0, 100.0)
        _choice("material.dilatancy_volume", self.dilatancy_volume, DILATANCY_VOLUMES)
        if self.packing_state:
            if self.loose_fraction is not None:
                raise CaseError("material.loose_fraction", "does not apply with "
                                "dilatancy_volume 'state' (the continuum stays isochoric and "
                                "is stress-free below critical_density); remove it")
            keys = keys[:2]
        for key in keys[1:]:
            if getattr(self, key) is None:
                raise CaseError(f"material.{key}", "is required with material.dilatancy (the "
                                "steady phi_eq(I) = phi_c - b I and the stress-free fraction; "
                                'from = "calibration" sets them)')
        key = "material.dilatancy_phi_c" if self.dilatancy_phi_c is not None else \
            "material.critical_density"   # phi_c defaults to critical_density / grain_density
        _in_range(key, self.phi_eq_0, 0.0, 1.0, lo_open=True)
        _in_range("material.dilatancy_phi_slope", self.dilatancy_phi_slope, 0.0, 10.0)
        if not self.packing_state:
            _in_range("material.loose_fraction", self.loose_fraction, 0.0,
                      min(self.settled_packing, 1.0))

    @property
    def settled_packing(self) -> float:
        """density / grain_density, the volume fraction of the column at rest: where the
        dilatant mu(I)'s packing state starts."""
        return self.density / self.grain_density

    @property
    def packing_state(self) -> bool:
        """True for the dilatant mu(I) with its packing as a particle state."""
        return self.dilatancy is not None and self.dilatancy_volume == "state"

    @property
    def phi_eq_0(self) -> float:
        """phi_c of the dilatant mu(I)'s phi_eq(I): ``dilatancy_phi_c`` or, unset,
        critical_density / grain_density."""
        if self.dilatancy_phi_c is not None:
            return self.dilatancy_phi_c
        return self.critical_density / self.grain_density

    def _validate_hysteresis(self):
        if self.mu_start is None:
            if self.mu_floor is not None:
                raise CaseError("material.mu_floor", "applies only with material.mu_start "
                                "(the hysteretic mu(I)); set mu_start or remove mu_floor")
            return
        if self.model != "mu_i":
            raise CaseError("material.mu_start", "applies to the mu_i model (got model "
                            f"{self.model!r}); remove it or use model 'mu_i'")
        floor = self.mu_s if self.mu_floor is None else self.mu_floor
        if self.mu_floor is not None:
            _in_range("material.mu_floor", self.mu_floor, self.mu_s, self.mu_2)
        _in_range("material.mu_start", self.mu_start, floor, self.mu_2)

    @property
    def hysteretic(self) -> bool:
        """True for the hysteretic mu(I) (``mu_start`` set)."""
        return self.mu_start is not None and self.model == "mu_i"

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def lame_lambda(self) -> float:
        nu = self.poisson_ratio
        return self.youngs_modulus * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def p_wave_speed(self) -> float:
        """sqrt((lambda + 2 G) / rho) [m/s], the fastest elastic wave."""
        return math.sqrt((self.lame_lambda + 2.0 * self.shear_modulus) / self.density)


@dataclass(frozen=True)
class Domain:
    """Background grid. ``length`` / ``height`` default to room for the runout (see
    :func:`default_domain`); the cell size is ``cell_size`` or L0 / ``cells_per_width``."""

    length: float | None = None
    height: float | None = None
    cells_per_width: int = 20
    cell_size: float | None = None
    particles_per_cell: int = 2

    def validate(self):
        _positive("domain.length", self.length, allow_none=True)
        _positive("domain.height", self.height, allow_none=True)
        cells = self.cells_per_width
        if not isinstance(cells, int) or isinstance(cells, bool) or cells < 1:
            raise CaseError("domain.cells_per_width", f"must be an integer >= 1 (got {cells!r})")
        _positive("domain.cell_size", self.cell_size, allow_none=True)
        if not isinstance(self.particles_per_cell, int) or not 1 <= self.particles_per_cell <= 6:
            raise CaseError("domain.particles_per_cell",
                            f"must be an integer from 1 to 6 per direction (got {self.particles_per_cell!r})")


@dataclass(frozen=True)
class Base:
    """The base y = 0: ``no-slip``, ``coulomb`` (with ``friction``) or ``free-slip``."""

    condition: str = "no-slip"
    friction: float = 0.0

    def validate(self):
        _choice("base.condition", self.condition, BASES)
        _in_range("base.friction", self.friction, 0.0, 10.0)
        if self.condition == "coulomb" and self.friction <= 0.0:
            raise CaseError("base.friction", "must be > 0 for a coulomb base (use free-slip for 0)")


@dataclass(frozen=True)
class Gate:
    """The gate at x = L0: ``instant`` (gone at t = 0), ``closed`` (never released: a
    geostatic check) or ``lift`` (raised from the base at ``lift_speed`` m/s)."""

    mode: str = "instant"
    lift_speed: float = 1.0

    def validate(self):
        _choice("gate.mode", self.mode, GATES)
        _positive("gate.lift_speed", self.lift_speed)


#: Default ``solver.pic_viscosity_number`` of the granular models: the numerical viscosity
#: of the FLIP/PIC relaxation in units of L0 sqrt(g L0). Its viscous length over the time
#: scale sqrt(L0 / g), sqrt(nu sqrt(L0 / g)) = sqrt(number) L0 = 0.14 L0, spans 2.3 cells at
#: the 16 cells across L0 that published studies start from (docs/references.md): the smallest
#: regularisation that is resolved there. Measured (benchmarks/results/convergence.md): with it
#: the runout changes < 10 % from 16 to 32 cells at a = 0.55 ... 2.7 (1-2 % from 32 to 64 at
#: a = 0.7); a 4 x smaller one (0.07 L0, 1.1 cells at 16) is not resolved at 16 cells
#: (+17 % to 32, then +1 %); pure FLIP never converges (+10 % per halving).
PIC_VISCOSITY_NUMBER = 0.02
GRANULAR_MODELS = ("mu_i", "drucker_prager", "nonlocal")
BLEND_KEYS = ("flip", "pic_time", "pic_viscosity", "pic_viscosity_number")


@dataclass(frozen=True)
class Solver:
    """Numerics. ``dt`` None picks ``cfl`` h / c_p; ``t_end`` None runs 10 sqrt(H0 / g).

    ``shape`` is ``quadratic`` (the B-spline, default), ``linear`` (with the modified update
    of mpm/src/step.c) or ``gimp`` (uGIMP, Bardenhagen & Kober 2004: each particle a square
    of half-width l_p = half the initial particle spacing, fixed; axisymmetric with the
    r-weighted integrals of Nairn & Guilkey 2015; mpm/src/shape.h, docs/numerics.md). uGIMP
    takes ``transfer = "flip"`` only. ``cpdi`` is CPDI1 (Sadeghirad, Brannon & Burghardt
    2011): each particle the parallelogram x_p + F [-l_p, l_p]^2 carried by its deformation
    gradient, the weights the average of the linear hats from its four corners, USL with the
    linear spline's modified update (in r-z with the r-weighted averages over the domain's
    ring); ``transfer = "flip"`` and a model other than ``nonlocal`` only.
    ``cpdi_max_aspect`` (default :data:`CPDI_MAX_ASPECT`, >= 1, or ``inf`` for unbounded
    CPDI1) bounds the aspect ratio of each CPDI domain: past it the domain keeps its area,
    rotation and principal axes and its stretches are capped (a particle's own ``p_F`` is
    untouched); without it the domains of the tall collapse stretch into needles and a front
    particle goes non-finite (mpm/src/shape.h, benchmarks/results/shapes.md).

    ``transfer`` is ``flip`` (the FLIP/PIC blend) or ``apic``. The blend is set by one of
    four keys; by default (none given) it is the relaxation of ``pic_viscosity_number``
    for the granular models and pure FLIP for ``elastic``:

    - ``flip``: a fixed FLIP fraction every step (1 = pure FLIP, the source paper's MPM).
      A fraction per step is not time-step consistent: the PIC part damps every step, so
      at the elastic time step even 1 % of it is a large numerical viscosity
      (~(1 - flip) h^2 / dt) that grows as h shrinks. At a = 0.7, 16 cells across L0, the
      runout is 1.02 with flip = 1, 0.55 with 0.99 and 0.21 with 0.9, and dividing dt by 4
      moves it +12 % (pure FLIP) or -18 % (APIC).
    - ``pic_time`` [s]: a relaxation in time, flip = exp(-dt / pic_time) each step, so the
      sub-grid velocity noise of FLIP is damped at the rate 1 / pic_time whatever the time
      step (dt / 4 moves the runout < 3 %).
    - ``pic_viscosity`` [m^2/s]: the same relaxation with pic_time = h^2 / pic_viscosity.
      The PIC part relaxes each particle towards the grid-smoothed velocity, whose
      difference from the particle field is ~h^2 times its Laplacian, so a relaxation time
      acts as a numerical viscosity ~h^2 / pic_time; held fixed, it makes the problem
      mesh-convergent. With a fixed pic_time instead, it falls by 4 per halving of h and
      the runout grows at each refinement (0.871, 1.158, 1.325 at 16, 32, 64 cells, against
      0.871, 0.937, 0.951 with the viscosity held).
    - ``pic_viscosity_number``: pic_viscosity = number L0 sqrt(g L0), the same at every
      column size (default :data:`PIC_VISCOSITY_NUMBER` for ``mu_i`` and
      ``drucker_prager``; 0 is pure FLIP).

    The viscosity is a regularisation of fixed size, not physics: the runout converges to
    that of the model plus this viscosity and depends on its value (at a = 0.7 and 64
    cells: 0.95 at number 0.02, 1.17 at 0.005; about -0.2 L0 per factor 4). Pure FLIP
    does not converge at all (+10 % per halving of h, and at a fixed h it moves with dt).
    The measurements are in benchmarks/results/convergence.md.

    ``xpic_order`` m > 0 replaces the blend by XPIC(m) (Hammerquist & Nairn 2017,
    mpm/src/xpic.c): V <- V + S dv - (I - A)^m V with A = S S+ the particle -> grid ->
    particle map. The part of the particle velocity the grid cannot carry (FLIP's null-space
    noise) is removed whole every step, as by PIC, while a mode the grid carries (eigenvalue
    lambda of A) loses only (1 - lambda)^m of itself: m = 1 is PIC, and the damping of
    resolved motion falls geometrically with m. It costs m extra scatters and gathers a step.
    0 (default) keeps the blend. ``xpic_interval`` (in sqrt(H0/g); None: every step) runs that
    XPIC(m) step once per interval and pure FLIP between: a filter of FLIP's null space at a
    fixed physical rate, whose count per unit time does not grow as dt falls. Each XPIC step
    costs about (2 m + 1) / 3 plain steps (m scatters, m + 1 gathers); at m = 32 and
    interval 0.05 a plane a = 1.4 run took 5 % longer at 16 cells across L0 and the same
    within 2 % at 32 (docs/speed.md).

    ``sort_every`` sorts the particles by grid cell every that many steps inside the step
    loop (0: never), for memory locality and compact per-thread grid boxes; the results
    are the same to round-off (the order of the nodal sums changes), and the particle
    arrays are always handed back in their original order.

    ``settle`` (default true) first brings the column to rest under gravity behind the
    closed gate with Cundall's local damping of coefficient ``settle_damping`` (0.7, the
    PFC default; :func:`mpm.run.settle`), switched off at release; the stress is then
    geostatic (sigma_yy = -rho g (H - y) within 0.4 %, K0 = nu / (1 - nu)) whatever
    ``initial_stress`` was. ``stop_at_rest`` ends a run by the rest criterion of
    :mod:`mpm.rest` (the ``stopped`` verdict's too): the largest grid kinetic energy of each
    output interval at most ``rest_tolerance`` times its peak, the front within a particle
    spacing, for ``rest_window`` sqrt(H0/g).

    ``pressure`` is ``particle`` (each particle's own) or ``linear`` (after each stress
    update, the mass-weighted linear least-squares fit over its grid cell,
    mpm/src/pressure.c). The fit removes the particle-scale pressure noise that leaves much
    of the flowing mass stress-free, but it does not make the runout mesh-converged."""

    shape: str = "quadratic"
    cpdi_max_aspect: float = CPDI_MAX_ASPECT
    step_order: str = "usl"
    transfer: str = "flip"
    flip: float | None = None
    pic_time: float | None = None
    pic_viscosity: float | None = None
    pic_viscosity_number: float | None = None
    xpic_order: int = 0
    xpic_interval: float | None = None
    dt: float | None = None
    cfl: float = 0.4
    t_end: float | None = None
    threads: int = 1
    sort_every: int = 50
    pressure: str = "particle"
    gravity: float = STANDARD_GRAVITY
    initial_stress: str = "zero"
    damping: float = 0.0
    settle: bool = True
    settle_damping: float = 0.7
    stop_at_rest: bool = True
    rest_tolerance: float = REST_TOLERANCE
    rest_window: float = REST_WINDOW

    def validate(self):
        _choice("solver.shape", self.shape, SHAPES)
        if self.shape == "gimp" and self.transfer == "apic":
            raise CaseError("solver.transfer", "apic is not built for shape = \"gimp\" (its "
                            "inertia matrix D_p is not the B-spline's h^2 / 4); use transfer = \"flip\"")
        if self.shape == "cpdi" and self.transfer == "apic":
            raise CaseError("solver.transfer", "apic is not built for shape = \"cpdi\" (its "
                            "inertia matrix of a deformed domain); use transfer = \"flip\"")
        if not isinstance(self.cpdi_max_aspect, (int, float)) or isinstance(self.cpdi_max_aspect, bool) \
                or not self.cpdi_max_aspect >= 1.0:
            raise CaseError("solver.cpdi_max_aspect", "must be a number >= 1 (the largest aspect ratio "
                            f"of a CPDI particle domain) or inf (unbounded) (got {self.cpdi_max_aspect!r})")
        if self.shape != "cpdi" and self.cpdi_max_aspect != CPDI_MAX_ASPECT:
            raise CaseError("solver.cpdi_max_aspect", f"applies to shape = \"cpdi\" only (got shape = "
                            f"{self.shape!r})")
        _choice("solver.step_order", self.step_order, STEP_ORDERS)
        _choice("solver.transfer", self.transfer, TRANSFERS)
        _choice("solver.pressure", self.pressure, PRESSURES)
        if self.flip is not None:
            _in_range("solver.flip", self.flip, 0.0, 1.0)
        _positive("solver.pic_time", self.pic_time, allow_none=True)
        _positive("solver.pic_viscosity", self.pic_viscosity, allow_none=True)
        if self.pic_viscosity_number is not None:
            _in_range("solver.pic_viscosity_number", self.pic_viscosity_number, 0.0, 10.0)
        given = [k for k in BLEND_KEYS if getattr(self, k) is not None]
        if len(given) > 1:
            raise CaseError(f"solver.{given[1]}", "each of solver." + ", solver.".join(BLEND_KEYS)
                            + f" sets the FLIP/PIC blend: give one (got {' and '.join(given)})")
        if given and self.transfer != "flip":
            raise CaseError(f"solver.{given[0]}", f"applies to transfer = \"flip\" only (got {self.transfer!r})")
        if not isinstance(self.xpic_order, int) or isinstance(self.xpic_order, bool) \
                or not 0 <= self.xpic_order <= 100:
            raise CaseError("solver.xpic_order", "must be an integer from 0 (off: the FLIP/PIC blend) "
                            f"to 100 (got {self.xpic_order!r})")
        if self.xpic_order > 0:
            if self.transfer != "flip":
                raise CaseError("solver.xpic_order", f"applies to transfer = \"flip\" only (got "
                                f"{self.transfer!r})")
            blended = [k for k in given if getattr(self, k) != (1.0 if k == "flip" else 0.0)]
            if blended:
                raise CaseError(f"solver.{blended[0]}", "solver.xpic_order replaces the FLIP/PIC blend: "
                                f"leave solver.{blended[0]} out (or pure FLIP) when xpic_order > 0")
        if self.xpic_interval is not None:
            _positive("solver.xpic_interval", self.xpic_interval)
            if self.xpic_order == 0:
                raise CaseError("solver.xpic_interval", "sets how often the XPIC step runs: give "
                                "solver.xpic_order >= 1 with it (got xpic_order = 0)")
        _positive("solver.dt", self.dt, allow_none=True)
        _in_range("solver.cfl", self.cfl, 0.0, 1.0, lo_open=True)
        _positive("solver.t_end", self.t_end, allow_none=True)
        if not isinstance(self.threads, int) or isinstance(self.threads, bool) or not 1 <= self.threads <= 256:
            raise CaseError("solver.threads", f"must be an integer from 1 to 256 (got {self.threads!r})")
        if not isinstance(self.sort_every, int) or isinstance(self.sort_every, bool) \
                or not 0 <= self.sort_every <= 1_000_000:
            raise CaseError("solver.sort_every",
                            f"must be an integer from 0 (never sort) to 1000000 steps (got {self.sort_every!r})")
        _in_range("solver.gravity", self.gravity, 0.0, 1e3)
        _choice("solver.initial_stress", self.initial_stress, INITIAL_STRESSES)
        _in_range("solver.damping", self.damping, 0.0, 1e6)
        if not isinstance(self.stop_at_rest, bool):
            raise CaseError("solver.stop_at_rest", f"must be true or false (got {self.stop_at_rest!r})")
        # the settle phase and the rest criterion: mpm.run.settle, mpm.rest
        if not isinstance(self.settle, bool):
            raise CaseError("solver.settle", f"must be true or false (got {self.settle!r})")
        _in_range("solver.settle_damping", self.settle_damping, 0.0, 1.0, lo_open=True, hi_open=True)
        _in_range("solver.rest_tolerance", self.rest_tolerance, 0.0, 1.0, lo_open=True, hi_open=True)
        _positive("solver.rest_window", self.rest_window)


@dataclass(frozen=True)
class Output:
    """What is written: the series every ``series_dt`` s (None: sqrt(H0/g) / 20) and
    ``snapshots`` particle states evenly spaced in time (0 for none). ``vtk`` also writes
    each snapshot as a ParaView file (``vtk/``, with a ``.pvd`` time collection; needs the
    optional extra ``vtk``). ``checkpoint_every``: a restart checkpoint every that many
    series times (0: never; None: at each snapshot), and ``checkpoint_wall_s``: also at the
    first series time after that many seconds of wall time since the last one (None:
    never), see :mod:`mpm.checkpoint`."""

    series_dt: float | None = None
    snapshots: int = 10
    vtk: bool = False
    checkpoint_every: int | None = None
    checkpoint_wall_s: float | None = None

    def validate(self):
        _positive("output.series_dt", self.series_dt, allow_none=True)
        if not isinstance(self.snapshots, int) or isinstance(self.snapshots, bool) or not 0 <= self.snapshots <= 10000:
            raise CaseError("output.snapshots", f"must be an integer from 0 to 10000 (got {self.snapshots!r})")
        if not isinstance(self.vtk, bool):
            raise CaseError("output.vtk", f"must be true or false (got {self.vtk!r})")
        every = self.checkpoint_every
        if every is not None and (not isinstance(every, int) or isinstance(every, bool)
                                  or not 0 <= every <= 10**9):
            raise CaseError("output.checkpoint_every",
                            f"must be an integer >= 0 series times (0: never; got {every!r})")
        _positive("output.checkpoint_wall_s", self.checkpoint_wall_s, allow_none=True)


@dataclass(frozen=True)
class Obstacle:
    """A rigid wall across the runout (``mpm/src/obstacle.c``): its face ``distance`` m beyond
    the gate (at x = L0 + distance; None: no obstacle), ``height`` ``"full"`` (the domain's)
    or in metres, its face ``friction`` ``frictionless``, ``coulomb`` (with ``coefficient``)
    or ``no-slip``. The face stands on the node line nearest L0 + distance."""

    distance: float | None = None
    height: str | float = "full"
    friction: str = "frictionless"
    coefficient: float = 0.0

    def validate(self):
        if self.distance is not None:
            d = self.distance
            if not isinstance(d, (int, float)) or isinstance(d, bool) or not math.isfinite(d) or d < 0:
                raise CaseError("obstacle.distance", f"must be a number of metres >= 0 (got {d!r})")
        if self.height != "full":
            h = self.height
            if not isinstance(h, (int, float)) or isinstance(h, bool) or not math.isfinite(h) or h <= 0:
                raise CaseError("obstacle.height", f"must be \"full\" or a positive number of metres (got {h!r})")
        _choice("obstacle.friction", self.friction, OBSTACLE_FRICTIONS)
        _in_range("obstacle.coefficient", self.coefficient, 0.0, 10.0)
        if self.friction == "coulomb" and self.coefficient <= 0.0:
            raise CaseError("obstacle.coefficient", "must be > 0 for a coulomb face (use frictionless for 0)")
        if self.friction != "coulomb" and self.coefficient != 0.0:
            raise CaseError("obstacle.coefficient", f"is read only with friction = \"coulomb\" (got "
                            f"{self.coefficient!r} with {self.friction!r})")

    @property
    def present(self) -> bool:
        return self.distance is not None


SECTIONS = {
    "column": Column, "material": Material, "domain": Domain, "base": Base,
    "gate": Gate, "solver": Solver, "output": Output, "obstacle": Obstacle,
}

#: The keys a ``[material]`` table holds beside the :class:`Material` fields: ``from`` names a
#: DEM calibration and ``diameter`` the grain size the column stands for; both are resolved
#: into Material fields before validation (mpm/calibration.py).
MATERIAL_FROM_KEYS = ("from", "diameter")


def section_keys(section: str) -> tuple[str, ...]:
    """Every key a case file's ``[section]`` may hold: the section's fields, and for
    ``material`` also :data:`MATERIAL_FROM_KEYS`."""
    keys = tuple(f.name for f in fields(SECTIONS[section]))
    return keys + MATERIAL_FROM_KEYS if section == "material" else keys


@dataclass(frozen=True)
class Case:
    """A whole MPM case; build it with :func:`case_from_dict` or :func:`load_case`."""

    column: Column = field(default_factory=Column)
    material: Material = field(default_factory=Material)
    domain: Domain = field(default_factory=Domain)
    base: Base = field(default_factory=Base)
    gate: Gate = field(default_factory=Gate)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    obstacle: Obstacle = field(default_factory=Obstacle)
    preset: str | None = None

    def validate(self) -> "Case":
        for name in SECTIONS:
            getattr(self, name).validate()
        if self.solver.shape == "cpdi":   # CPDI1 is built for local models (plane and r-z)
            if self.material.model == "nonlocal":
                raise CaseError("material.model", "\"nonlocal\" is not built for shape = \"cpdi\" "
                                "(its fluidity has no CPDI projection); use mu_i, drucker_prager or elastic")
        if self.solver.pressure == "linear" and (self.material.dilatancy is not None
                                                 or self.material.depth_friction != "off"):
            # the fit's projection caps the deviator at mu_2 p and switches at critical_density
            # (mpm/src/pressure.c), which these laws' frictions and switch go beyond
            raise CaseError("solver.pressure", "\"linear\" is not built for material.dilatancy "
                            "or material.depth_friction (its projection caps the friction at "
                            "mu_2); use \"particle\"")
        return self

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def with_values(self, overrides: dict[str, dict[str, Any]]) -> "Case":
        """A copy with ``{section: {key: value}}`` replaced (unknown keys are errors)."""
        return case_from_dict(overrides, base=self)


def case_from_dict(data: dict[str, Any], base: Case | None = None) -> Case:
    """Build and validate a case from ``{section: {key: value}}`` over ``base``."""
    case = base or Case()
    changes = {}
    for section, values in data.items():
        if section == "preset":
            changes["preset"] = values
            continue
        if section not in SECTIONS:
            raise CaseError(section, f"unknown section (allowed: {', '.join(SECTIONS)})")
        if not isinstance(values, dict):
            raise CaseError(section, "must be a table of keys")
        if section == "material":  # [material] from = "calibration": the numbers (mpm/calibration.py)
            values = _material_from(values)
        cls = SECTIONS[section]
        known = {f.name: f for f in fields(cls)}
        for key in values:
            if key not in known:
                raise CaseError(f"{section}.{key}", f"unknown key (allowed: {', '.join(known)})")
        current = changes.get(section, getattr(case, section))
        coerced = {k: _coerce(f"{section}.{k}", known[k], v) for k, v in values.items()}
        if section == "solver":
            coerced = _blend_overrides(current, coerced)
        changes[section] = replace(current, **coerced)
    return replace(case, **changes).validate()


def _material_from(values: dict[str, Any]) -> dict[str, Any]:
    from .calibration import CalibrationError, resolve_material
    try:
        return resolve_material(values)
    except CalibrationError as exc:
        raise CaseError(exc.key, exc.message) from None


def _blend_overrides(current: "Solver", coerced: dict[str, Any]) -> dict[str, Any]:
    """An overlay that sets one blend key, or an APIC transfer, replaces the base's blend:
    TOML cannot unset a key, so a base that sets ``flip`` (the seed preset) could otherwise
    never be given ``pic_time`` or ``transfer = "apic"``. Two blend keys in one overlay
    are still an error (validate)."""
    if any(k in coerced for k in BLEND_KEYS) or coerced.get("transfer") == "apic":
        return {**{k: None for k in BLEND_KEYS if getattr(current, k) is not None}, **coerced}
    return coerced


def _coerce(key, fld, value):
    """Accept an int where a float is declared (TOML writes 1 for 1.0); nothing else."""
    if isinstance(value, int) and not isinstance(value, bool) and "float" in str(fld.type):
        return float(value)
    return value


def load_case(path: str | Path, overrides: dict[str, dict[str, Any]] | None = None) -> Case:
    """Read a TOML case file, apply ``overrides``, validate. Errors name the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CaseError("case", f"file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseError("case", f"{path} is not valid TOML: {exc}") from None
    case = case_from_dict(data)
    return case.with_values(overrides) if overrides else case


def seed_preset(aspect: float = 0.7) -> Case:
    """The source paper's set-up (docs/design.md, seed preset).

    Plane strain, domain 1.0 m x 0.15 m at h = 0.01 m (100 x 15 cells), column height
    H0 = 0.14 m and width L0 = H0 / a (0.2 m at a = 0.7: 1120 particles), 2 x 2 particles
    per cell, zero initial stress, frictionless base, linear shape functions, USL, FLIP,
    E = 20 MPa, rho = 1500 kg/m3, nu = 0.42, mu_s = 0.3819, mu_2 = 0.6435,
    xi = 11.233 m^0.5 kg^-0.5, dt = 3e-6 s, run for 1 s. The paper states no end time;
    1 s is about 8 sqrt(H0 / g) at H0 = 0.14 m.
    """
    height = 0.14
    return case_from_dict({
        "preset": "seed",
        "column": {"geometry": "plane", "aspect": float(aspect), "width": height / aspect},
        "material": {"model": "mu_i"},
        "domain": {"length": 1.0, "height": 0.15, "cell_size": 0.01, "particles_per_cell": 2},
        "base": {"condition": "free-slip"},
        "gate": {"mode": "instant"},
        "solver": {"shape": "linear", "transfer": "flip", "flip": 1.0, "dt": 3e-6, "t_end": 1.0,
                   "initial_stress": "zero", "pressure": "particle",
                   "settle": False, "stop_at_rest": False},
    })


PRESETS = {"seed": seed_preset}
