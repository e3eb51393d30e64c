"""``[material] from = "calibration"``: what may stand beside it, in a case and in a campaign.

The keys allowed beside ``from`` are derived from mpm.config's [material] schema minus what
the calibration sets or contradicts (mpm/calibration.py), so a new model key is accepted
without a hand-written list; a calibrated key is refused with one line naming it and what
is allowed.
"""
from __future__ import annotations

import subprocess
import sys

import pytest

import mpm.calibration as calibration
from comparisons.campaign import CampaignError, load_campaign, resolved_case
from mpm import config
from mpm.config import CaseError, case_from_dict

SHIPPED = calibration.SHIPPED


def shipped():
    import json
    import tomllib
    material = tomllib.loads((SHIPPED / "material.toml").read_text())["material"]
    d_cal = json.loads((SHIPPED / "calibration.json").read_text())["grains"]["diameter"]
    return material, d_cal


def test_the_allowed_keys_are_the_schema_minus_the_calibrated_ones():
    assert set(calibration.CALIBRATED) <= set(calibration.REFUSED_BESIDE_FROM)
    material, _ = shipped()
    # every number the calibration ships is refused beside it (its model is the one choice)
    assert set(material) - {"model"} <= set(calibration.CALIBRATED)
    assert set(calibration.ALLOWED_BESIDE_FROM) == {
        "model", "youngs_modulus", "poisson_ratio", "grain_diameter", "nonlocal_amplitude",
        "nonlocal_form", "mu_start", "mu_floor",
        "diameter", "yield_shape", "dilatancy", "dilatancy_volume", "dilatancy_contracts",
        "loose_fraction", "depth_friction"}
    assert not set(calibration.ALLOWED_BESIDE_FROM) & set(calibration.REFUSED_BESIDE_FROM)
    assert calibration.ALLOWED_BESIDE_FROM == calibration.beside_from(config.section_keys("material"))
    # a key added to the schema is allowed beside from without editing a list
    assert "new_model_knob" in calibration.beside_from(config.section_keys("material")
                                                       + ("new_model_knob",))


def test_the_nonlocal_model_runs_with_the_calibrated_material():
    material, d_cal = shipped()
    m = case_from_dict({"material": {"from": "calibration", "model": "nonlocal",
                                     "nonlocal_amplitude": 0.6}}).material
    assert (m.model, m.nonlocal_amplitude) == ("nonlocal", 0.6)
    assert (m.mu_s, m.mu_2, m.xi, m.critical_density, m.density) == tuple(
        material[k] for k in ("mu_s", "mu_2", "xi", "critical_density", "density"))
    assert m.grain_diameter == d_cal            # the d that xi stands for, not the glass beads'
    scaled = case_from_dict({"material": {"from": "calibration", "model": "nonlocal",
                                          "diameter": 0.005}}).material
    assert scaled.grain_diameter == 0.005
    assert scaled.xi == pytest.approx(material["xi"] * d_cal / 0.005, rel=1e-15)
    given = case_from_dict({"material": {"from": "calibration", "model": "nonlocal",
                                         "diameter": 0.005, "grain_diameter": 0.001}}).material
    assert given.grain_diameter == 0.001        # a model choice: given, it stays
    local = case_from_dict({"material": {"from": "calibration", "poisson_ratio": 0.3}}).material
    assert local.model == "mu_i" and local.poisson_ratio == 0.3
    assert local.grain_diameter == d_cal   # every model: the d the calibrated grains have


@pytest.mark.parametrize("key,value,why", [
    ("mu_s", 0.4, "the calibration sets it"),
    ("mu_2", 0.9, "the calibration sets it"),
    ("xi", 3.0, "the calibration sets it"),
    ("I_0", 0.3, "the calibration sets it, as xi"),
    ("critical_density", 1300.0, "the calibration sets it"),
    ("density", 1400.0, "the calibration sets it"),
    ("friction", 0.5, "whose friction the calibration measures as mu_s"),
    ("cohesion", 10.0, "cohesionless"),
    ("calibration", "x", "material.from writes it"),
    ("mu", 0.5, "not a [material] key"),
])
def test_a_key_the_calibration_sets_is_refused_beside_from(key, value, why):
    with pytest.raises(CaseError) as err:
        case_from_dict({"material": {"from": "calibration", key: value}})
    message = str(err.value)
    assert message.startswith(f"material.{key}: not allowed beside material.from: ")
    assert why in message
    assert message.endswith("allowed beside it: " + ", ".join(calibration.ALLOWED_BESIDE_FROM))
    assert "\n" not in message


@pytest.mark.parametrize("model", ["drucker_prager", "elastic"])
def test_a_model_that_does_not_use_the_calibrated_mu_i_is_refused(model):
    with pytest.raises(CaseError, match="material.model: must be mu_i or nonlocal beside "
                                        f"material.from.*got '{model}'"):
        case_from_dict({"material": {"from": "calibration", "model": model}})


CAMPAIGN = """[base.column]
width = 0.05
[engine.mpm.material]
from = "calibration"
diameter = 0.0025
{extra}
[product]
aspect = [0.5]
engine = ["mpm", "dem"]
"""


def test_a_campaign_takes_the_nonlocal_model_beside_from(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN.format(extra='model = "nonlocal"\nnonlocal_amplitude = 0.5'))
    campaign = load_campaign(path)
    mpm_point = next(p for p in campaign.points if p.engine == "mpm")
    material = resolved_case(mpm_point)["material"]
    assert (material["model"], material["nonlocal_amplitude"]) == ("nonlocal", 0.5)
    assert material["grain_diameter"] == 0.0025


def test_a_campaign_refuses_a_calibrated_key_beside_from_when_it_is_read(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN.format(extra="mu_s = 0.45"))
    with pytest.raises(CampaignError, match=r"^mpm-a0.5: material.mu_s: not allowed beside "
                                            "material.from: the calibration sets it"):
        load_campaign(path)
    # and from the command line: exit 2, one line, nothing run
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "comparisons.cli", "campaign", str(path),
                             "--out", str(out)], capture_output=True, text=True)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert "material.mu_s: not allowed beside material.from" in lines[0]
    assert "allowed beside it: model, " in lines[0]
    assert not out.exists()


def test_a_calibrated_key_set_by_the_base_is_refused_beside_an_overlays_from(tmp_path):
    """The check is on each point's merged [material]: mu_s in [base.material] and from in
    [engine.mpm.material] is the same contradiction."""
    path = tmp_path / "c.toml"
    path.write_text("[base.material]\nmu_s = 0.45\n" + CAMPAIGN.format(extra=""))
    with pytest.raises(CampaignError, match="material.mu_s: not allowed beside material.from"):
        load_campaign(path)
