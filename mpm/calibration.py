"""``[material] from = "calibration"``: the material numbers of a DEM calibration directory.

A calibration directory (written by ``collapse calibrate``, see ``dem_reference.calibrate``)
holds ``material.toml`` (a plain ``[material]`` section) and ``calibration.json``.
`resolve_material` turns a ``[material]`` table that names one with ``from`` into plain
numbers before the case is validated: ``from = "calibration"`` is the shipped calibration of
the default DEM grains (``dem_reference/data/calibration_default``), any other string is the
path of a calibration directory (relative to the working directory). Keys given beside
``from`` that the calibration sets (:data:`CALIBRATED`) or that would contradict it
(:data:`REFUSED_BESIDE_FROM`) are refused, so a number cannot silently differ from the
calibration it claims. Every other key of a ``[material]`` table (``mpm.config.section_keys``)
is a choice of the model, not a property of the grains, and is allowed
(:data:`ALLOWED_BESIDE_FROM`: ``model``, mu_i or nonlocal, the models that use the calibrated
mu(I); the elastic moduli, which the calibration does not measure; the nonlocal
``grain_diameter``, ``nonlocal_amplitude`` and ``nonlocal_form``; the hysteretic mu(I)'s
``mu_start`` and ``mu_floor``, which the calibration's material does not set (its stop and
start brackets measure them; ``dem_reference/data/README.md``); the dilatant mu(I)'s
``dilatancy`` (K, not measured), ``dilatancy_volume``, ``dilatancy_contracts`` and
``loose_fraction`` (by default the loosest steady flow), whose phi_eq(I) and grain density the
calibration sets; ``depth_friction``, whose h_stop law it sets; a new key of mpm.config
without editing this file; ``grain_diameter`` defaults to the d that xi stands for, for every model: the nonlocal
length and the harness's grain-scale front use it),
and ``diameter`` (m): the grain size the MPM column stands for, when it is not the calibrated
grains' own (a column compared nondimensionally with a DEM column of L0 / d grains across
stands for grains of its own L0 / (L0 / d)): mu_s, mu_2 and the volume fractions are
dimensionless and stay, while xi = I_0 / (d sqrt(rho_s)) is recomputed with this d.
The result carries ``calibration = "<directory> sha256:<hash of both files>"``, which
``run.json`` records with the resolved material.
"""
from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path

from . import config

SHIPPED = Path(__file__).resolve().parent.parent / "dem_reference" / "data" / "calibration_default"
"""The directory ``from = "calibration"`` names."""
#: What a calibration measures (its material.toml): given beside ``from`` a value would
#: silently override the measurement.
CALIBRATED = ("density", "mu_s", "mu_2", "xi", "critical_density")
#: Refused beside ``from``, with why: the calibrated keys, the grain properties of another
#: model that the calibration contradicts, and the record that ``from`` writes itself.
REFUSED_BESIDE_FROM = {
    **{key: "the calibration sets it, and a value here would override the measurement"
       for key in CALIBRATED},
    "I_0": "the calibration sets it, as xi = I_0 / (d sqrt(rho_s))",
    "friction": "a property of the grains, whose friction the calibration measures as mu_s",
    "cohesion": "a property of the grains, which the calibration measures cohesionless",
    "calibration": "material.from writes it",
    "grain_density": "the calibrated grains' density",
    "dilatancy_phi_c": "the calibration's steady phi(I) sets it",
    "dilatancy_phi_slope": "the calibration's steady phi(I) sets it",
    "depth_friction_rise": "the calibration's h_stop law sets it",
    "depth_friction_length": "the calibration's h_stop law sets it",
}


def beside_from(keys) -> tuple[str, ...]:
    """The keys of ``keys`` (a [material] schema) allowed beside ``from``: all but ``from``
    and :data:`REFUSED_BESIDE_FROM`."""
    return tuple(k for k in keys if k != "from" and k not in REFUSED_BESIDE_FROM)


#: Allowed beside ``from``: every other [material] key of mpm.config (model choices).
ALLOWED_BESIDE_FROM = beside_from(config.section_keys("material"))
#: The models that use the calibrated mu(I) numbers (``model`` beside ``from``).
MODELS_BESIDE_FROM = ("mu_i", "nonlocal")


class CalibrationError(ValueError):
    """A bad ``material.from``; ``key`` names the field."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message


def calibration_dir(name: str) -> Path:
    return SHIPPED if name == "calibration" else Path(name)


def check_beside_from(values: dict) -> None:
    """Refuse a key of the [material] table ``values`` (which holds ``from``) that is not
    allowed beside ``from``, and a ``model`` that does not use the calibrated mu(I).

    Raises
    ------
    CalibrationError
        ``material.<key>: ...`` saying why and what is allowed beside ``from``.
    """
    allowed = f"allowed beside it: {', '.join(ALLOWED_BESIDE_FROM)}"
    for key in sorted(set(values) - {"from", *ALLOWED_BESIDE_FROM}):
        why = REFUSED_BESIDE_FROM.get(key, "not a [material] key")
        raise CalibrationError(f"material.{key}", f"not allowed beside material.from: {why}; "
                               + allowed)
    model = values.get("model", MODELS_BESIDE_FROM[0])
    if model not in MODELS_BESIDE_FROM:
        raise CalibrationError("material.model", f"must be {' or '.join(MODELS_BESIDE_FROM)} "
                               f"beside material.from, the models that use the calibrated mu(I) "
                               f"(got {model!r})")


def resolve_material(values: dict) -> dict:
    """``values`` unchanged without ``from``; else the calibration's numbers (see module doc).

    Raises
    ------
    CalibrationError
        ``material.from: ...`` naming what is wrong (not a string, no such directory, no
        ``material.toml``, a key beside ``from``).
    """
    if "from" not in values:
        return values
    name = values["from"]
    if not isinstance(name, str) or not name:
        raise CalibrationError("material.from", f"must be \"calibration\" or the path of a calibration "
                         f"directory (got {name!r})")
    check_beside_from(values)
    path = calibration_dir(name)
    toml, record = path / "material.toml", path / "calibration.json"
    if record.is_file() and not toml.is_file():
        try:
            why = json.loads(record.read_text())["fit"]["error"]
        except (ValueError, KeyError, TypeError):
            why = "no material.toml"
        raise CalibrationError("material.from", f"the calibration in {path} has no material: {why}")
    if not (toml.is_file() and record.is_file()):
        raise CalibrationError("material.from", f"{path} is not a calibration directory (needs "
                         "material.toml and calibration.json; make one with `collapse calibrate`)")
    try:
        material = tomllib.loads(toml.read_text())["material"]
    except (tomllib.TOMLDecodeError, KeyError) as exc:
        raise CalibrationError("material.from", f"{toml} has no valid [material] section ({exc})") from None
    record_bytes = record.read_bytes()
    digest = hashlib.sha256(record_bytes + toml.read_bytes()).hexdigest()
    out = {k: v for k, v in material.items()}
    out.update({k: values[k] for k in ALLOWED_BESIDE_FROM if k in values and k != "diameter"})
    d = values.get("diameter")
    if d is not None and not (isinstance(d, (int, float)) and not isinstance(d, bool)
                              and 0 < d < float("inf")):
        raise CalibrationError("material.diameter", f"must be a positive number of metres (got {d!r})")
    try:
        rec = json.loads(record_bytes)
        d_cal = float(rec["grains"]["diameter"])
        xi = float(material["xi"])
    except (ValueError, KeyError, TypeError) as exc:
        raise CalibrationError("material.from", f"{record} has no grain diameter or xi ({exc})") from None
    if d is not None:
        out["xi"] = xi * d_cal / d  # xi = I_0 / (d sqrt(rho_s)): the same I_0 and rho_s, another d
    # the grain size the material stands for: the nonlocal length A d and the harness's
    # grain-scale front (comparisons/profiles.py grain_front); unless given
    out.setdefault("grain_diameter", d_cal if d is None else d)
    out.update(_dilatancy_numbers(rec, out))
    out.update(_depth_friction_numbers(rec, out))
    out["calibration"] = f"{path} sha256:{digest}" + (f" d={values['diameter']:g}" if "diameter" in values else "")
    return out


def _dilatancy_numbers(rec: dict, out: dict) -> dict:
    """The grains' density always, and with ``dilatancy`` in ``out`` the dilatant mu(I)'s
    measured numbers from the record ``rec``: phi_eq(I) = phi_c - b I (the steady flows' fit)
    and, unless given, ``loose_fraction`` = the loosest steady flow's phi (the lowest volume
    fraction at which the grains were measured to flow connected)."""
    try:
        numbers = {"grain_density": float(rec["grains"]["density"])}
        if out.get("dilatancy") is None:
            return numbers
        phi = rec["fit"]["phi_I"]
        numbers.update(dilatancy_phi_c=float(phi["phi_c"]), dilatancy_phi_slope=float(phi["b"]))
        steady = [float(p["phi"]) for p in rec["points"] if p.get("state") == "steady"]
    except (ValueError, KeyError, TypeError) as exc:
        raise CalibrationError("material.from", f"the calibration record has no grain density "
                               f"or steady phi(I) ({exc})") from None
    if "loose_fraction" not in out and out.get("dilatancy_volume", "plastic") == "plastic":
        if not steady:
            raise CalibrationError("material.loose_fraction", "the calibration has no steady "
                                   "flow to take it from; give it")
        numbers["loose_fraction"] = min(steady)
    return numbers


def _depth_friction_numbers(rec: dict, out: dict) -> dict:
    """With ``depth_friction`` in ``out``: the h_stop law's rise tan_2 - tan_1 and length L
    (in d) from the record's fit of the stopping angles (``mu_s_stop``, the law the material's
    mu_s comes from)."""
    if out.get("depth_friction", "off") == "off":
        return {}
    try:
        law = rec["fit"]["mu_s_stop"]
        numbers = {"depth_friction_rise": float(law["tan_2"]) - float(law["tan_1"]),
                   "depth_friction_length": float(law["L"])}
        form = law.get("form", "exponential")
    except (ValueError, KeyError, TypeError) as exc:
        raise CalibrationError("material.from", f"the calibration record has no h_stop law "
                               f"({exc})") from None
    if form != "exponential":
        raise CalibrationError("material.depth_friction", f"the calibration's h_stop law is "
                               f"{form!r}; the layer-depth friction is built for Pouliquen's "
                               "exponential form")
    return numbers
