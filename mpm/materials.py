"""Materials by name: the constitutive model codes and parameters read by the C kernel.

The update itself is ``mpm/src/constitutive.c`` (and its numpy twin in ``mpm/_reference``).
"""
from __future__ import annotations

import math

from .config import MODELS, NONLOCAL_FORMS, YIELD_SHAPES, Material
from .grid import codes

#: The constitutive models by name (:data:`mpm.config.MODELS`): their codes in the C kernel.
MATERIALS = codes("MODEL", MODELS)
#: The yield shapes by name (:data:`mpm.config.YIELD_SHAPES`): their codes in the C kernel.
YIELD_SHAPE_CODES = codes("YIELD_SHAPE", YIELD_SHAPES)
#: The nonlocal fluidity equations by name (:data:`mpm.config.NONLOCAL_FORMS`): their codes.
NL_FORM_CODES = codes("NL_FORM", NONLOCAL_FORMS)


def material_settings(material: Material, particle_spacing: float = 0.0) -> dict:
    """The material part of the settings dict: model code, moduli, mu(I) and DP values, and
    the nonlocal model's ``nl_k`` = (A d)^2 [m^2] (``mpm/src/fluidity.h``), and the hysteretic
    mu(I)'s ``mu_start`` and ``mu_floor`` (``mpm/src/constitutive.h`` 7.) when it is on, and
    the dilatant mu(I)'s ``dil_*`` (constitutive.h 8.; I_0 = xi d sqrt(rho_s)) when it is on,
    and the layer-depth friction's ``df_*`` (constitutive.h 9., mpm/src/depth.c: its length
    L d in metres, and half the ``particle_spacing`` [m] above the highest particle as the
    top of a column) when it is on."""
    hysteresis = {} if not material.hysteretic else {
        "mu_start": material.mu_start,
        "mu_floor": material.mu_s if material.mu_floor is None else material.mu_floor}
    dilatancy = {} if material.dilatancy is None else {
        "dil_k": material.dilatancy,
        "dil_phi_c": material.phi_eq_0,
        "dil_b": material.dilatancy_phi_slope,
        "dil_rho_s": material.grain_density,
        "dil_i0": material.xi * material.grain_diameter * math.sqrt(material.grain_density),
        "dil_rho_free": 0.0 if material.packing_state else
        material.loose_fraction * material.grain_density,
        "dil_contracts": int(material.dilatancy_contracts),
        "dil_state": int(material.packing_state)}
    depth = {} if material.depth_friction == "off" else {
        "df_rise": material.depth_friction_rise,
        "df_len": material.depth_friction_length * material.grain_diameter,
        "df_half": 0.5 * particle_spacing,
        "df_floor": int(material.depth_friction == "floor")}
    return {**hysteresis, **dilatancy, **depth,
        "model": MATERIALS[material.model],
        "G": material.shear_modulus,
        "lam": material.lame_lambda,
        "rho_c": material.critical_density,
        "mu_s": material.mu_s,
        "mu_2": material.mu_2,
        "xi": material.xi,
        "mu_dp": material.friction,
        "c_dp": material.cohesion,
        "yield_shape": YIELD_SHAPE_CODES[material.yield_shape],
        "nl_k": (material.nonlocal_amplitude * material.grain_diameter) ** 2,
        "nl_form": NL_FORM_CODES[material.nonlocal_form],
    }


def stable_dt(material: Material, h: float) -> float:
    """The elastic CFL limit h / c_p [s] with c_p = sqrt((lambda + 2 G) / rho)."""
    return h / material.p_wave_speed
