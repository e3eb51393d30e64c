"""The layer-depth friction (material.depth_friction; mpm/src/constitutive.h 9., depth.c): the
depth field against its definition (each particle reads the top of its own cell column, one
or two threads alike), the return of a particle with its shift against the plain mu(I) with
shifted frictions (``shift``) or floored at mu_s + dmu (``floor``), and a layer of uniform
depth whose every particle carries Pouliquen's tan theta_stop(h) as its yield friction.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import invariants, trial_stresses
from mpm import _core, calibration
from mpm.config import CaseError, Material
from mpm.materials import material_settings

# the default DEM grains' calibration (dem_reference/data/calibration_default): mu(I) and the
# h_stop law tan theta_stop(h) = 0.5025 + 0.5065 exp(-h / (6.18 d))
MU_S, MU_2, XI, RISE, LENGTH, D = 0.5025, 0.9237, 10.907, 0.5065, 6.18, 0.005
DT = 2e-6
H, NX, NY = 0.01, 41, 21          # the grid: 1 cm cells, 0.4 m x 0.2 m
SPACING = H / 3


def _material(**kw):
    base = dict(mu_s=MU_S, mu_2=MU_2, xi=XI, density=1377.0, critical_density=1358.0,
                grain_diameter=D, depth_friction="shift", depth_friction_rise=RISE,
                depth_friction_length=LENGTH)
    return Material(**{**base, **kw})


def _settings(threads=1, **kw):
    grid = {"shape": 1, "geometry": 0, "transfer": 0, "nx": NX, "ny": NY, "h": H, "ox": 0.0,
            "oy": 0.0, "base": 0, "base_mu": 0.0, "x_lo": 0.0, "x_hi": (NX - 1) * H,
            "y_lo": 0.0, "y_hi": (NY - 1) * H, "gate_x": math.inf, "gate_y0": -math.inf,
            "gate_speed": 0.0, "gravity": 9.81, "damping": 0.0, "local_damping": 0.0,
            "threads": threads}
    return {**grid, **material_settings(_material(**kw), SPACING), "dt": DT}


def _particles(x):
    n = len(x)
    return (np.ascontiguousarray(x, dtype=float), np.zeros((n, 2)), np.zeros((n, 4)),
            np.ones(n), np.ones(n), np.ones(n), np.zeros((n, 4)))


def _depth_field(x, threads=1):
    dmu = np.zeros(len(x))
    _core.depth_friction(_particles(x), _settings(threads), dmu)
    return dmu


def test_each_particle_reads_its_own_columns_depth():
    """A deposit with a different top in every cell column (random heights, some columns
    empty): dmu = rise exp(-(top + spacing / 2) / (L d)), top the highest particle of the
    particle's cell column; two threads give the same field."""
    rng = np.random.default_rng(3)
    tops = rng.uniform(0.2, 1.0, NX - 1) * (NY - 2) * H * (rng.random(NX - 1) < 0.8)
    x = []
    for c, top in enumerate(tops):
        for y in np.arange(SPACING / 2, top, SPACING):
            for k in range(3):
                x.append(((c + (k + 0.5) / 3) * H, y))
    x = np.array(x)
    rng.shuffle(x)
    col = np.floor(x[:, 0] / H).astype(int)
    top = np.full(NX - 1, -np.inf)
    np.maximum.at(top, col, x[:, 1])
    want = RISE * np.exp(-(top[col] + SPACING / 2) / (LENGTH * D))
    assert_allclose(_depth_field(x), want, rtol=1e-14)
    assert_allclose(_depth_field(x, threads=2), want, rtol=1e-14)


def test_uniform_layer_carries_the_stopping_angle_of_its_depth():
    """Every particle of a flat layer of depth h yields at Pouliquen's tan theta_stop(h) =
    mu_s + rise exp(-h / (L d)) (h = 2, 5, 10, 20 d), at rest below it and flowing above."""
    for depth_d in (2.0, 5.0, 10.0, 20.0):
        h = depth_d * D
        ys = np.arange(SPACING / 2, h, SPACING)
        h_read = ys[-1] + SPACING / 2
        x = np.array([((i + 0.5) * SPACING, y) for i in range(30) for y in ys])
        dmu = _depth_field(x)
        stop = MU_S + RISE * math.exp(-h_read / (LENGTH * D))
        assert_allclose(MU_S + dmu, stop, rtol=1e-14)
        s = _settings()
        p = 1000.0
        n = len(x)
        for ratio, flows in ((0.999 * stop, False), (1.001 * stop, True)):
            stress = np.tile([-p + ratio * p, -p - ratio * p, 0.0, -p], (n, 1))
            out = stress.copy()
            _core.stress_update(out, np.zeros((n, 4)), np.zeros(n), np.full(n, 1377.0), s,
                                None, dmu)
            assert np.any(out != stress, axis=1).all() == flows, (depth_d, ratio)


@pytest.mark.parametrize("form", ["shift", "floor"])
def test_return_is_the_plain_law_shifted_or_floored(form):
    """``shift``: the plain mu(I) with mu_s + dmu and mu_2 + dmu; ``floor``: the plain mu(I)
    with its tau floored at (mu_s + dmu) p, elastic below that; dmu = 0 is the plain law."""
    rng = np.random.default_rng(9)
    n = 5000
    stress = trial_stresses(rng, n, MU_2 + 0.3, top=1.0)
    L = rng.normal(scale=20.0, size=(n, 4))
    hoop = np.zeros(n)
    rho = np.full(n, 1377.0)
    dmu = rng.uniform(0.0, 0.3, n) * (rng.random(n) < 0.8)
    got = stress.copy()
    _core.stress_update(got, L, hoop, rho, _settings(depth_friction=form), None, dmu)
    plain = _material(depth_friction="off", depth_friction_rise=None, depth_friction_length=None)
    want = np.empty_like(stress)
    for k in range(n):
        if form == "shift":
            m = Material(**{**plain.__dict__, "mu_s": MU_S + dmu[k], "mu_2": MU_2 + dmu[k]})
        else:
            m = plain
        one = stress[k:k + 1].copy()
        _core.stress_update(one, L[k:k + 1], hoop[k:k + 1], rho[k:k + 1],
                            material_settings(m) | {"dt": DT})
        want[k] = one[0]
    if form == "floor":
        # the trial stress (elastic step) of the plain law, then the floor on tau
        trial = stress.copy()
        _core.stress_update(trial, L, hoop, rho, material_settings(Material(
            **{**plain.__dict__, "model": "elastic"})) | {"dt": DT})
        p, dev, tau_tr = invariants(trial)
        tau_w = invariants(want)[2]
        floor = (MU_S + dmu) * np.maximum(p, 0.0)
        tau_f = np.where(tau_tr <= floor, tau_tr, np.maximum(tau_w, floor))
        assert np.sum((p > 0) & (tau_tr > floor) & (tau_w < floor)) > 300   # the floor acts
        assert np.sum((p > 0) & (tau_tr <= floor) & (tau_w < tau_tr)) > 150  # held elastic
        scale = np.where(tau_tr > 0, tau_f / np.where(tau_tr > 0, tau_tr, 1.0), 1.0)
        want = np.where((p > 0)[:, None], scale[:, None] * dev - np.stack(
            [p, p, 0 * p, p], axis=1), 0.0)
    assert_allclose(got, want, rtol=1e-10, atol=1e-8)
    plain_all = stress.copy()
    _core.stress_update(plain_all, L, hoop, rho, material_settings(plain) | {"dt": DT})
    assert np.sum(np.any(np.abs(got - plain_all) > 1e-6, axis=1)) > 1000   # dmu mattered


@pytest.mark.parametrize("kw, key", [
    (dict(depth_friction="yes"), "material.depth_friction"),
    (dict(depth_friction_rise=None), "material.depth_friction_rise"),
    (dict(depth_friction_length=0.0), "material.depth_friction_length"),
    (dict(depth_friction="off"), "material.depth_friction_rise"),
    (dict(model="nonlocal"), "material.depth_friction"),
    (dict(mu_start=0.55), "material.depth_friction"),
])
def test_bad_depth_friction_input_names_the_field(kw, key):
    with pytest.raises(CaseError) as err:
        _material(**kw).validate()
    assert err.value.key == key


def test_calibration_sets_the_h_stop_law():
    import json
    rec = json.loads((calibration.SHIPPED / "calibration.json").read_text())
    law = rec["fit"]["mu_s_stop"]
    out = calibration.resolve_material({"from": "calibration", "depth_friction": "floor"})
    assert out["depth_friction_rise"] == law["tan_2"] - law["tan_1"]
    assert out["depth_friction_length"] == law["L"]
    Material(**out).validate()
    with pytest.raises(calibration.CalibrationError) as err:
        calibration.resolve_material({"from": "calibration", "depth_friction": "floor",
                                      "depth_friction_length": 3.0})
    assert err.value.key == "material.depth_friction_length"


def test_a_calibration_with_another_h_stop_form_names_depth_friction(tmp_path):
    import json
    import shutil
    d = tmp_path / "cal"
    shutil.copytree(calibration.SHIPPED, d)
    rec = json.loads((d / "calibration.json").read_text())
    rec["fit"]["mu_s_stop"]["form"] = "hyperbolic"
    (d / "calibration.json").write_text(json.dumps(rec))
    with pytest.raises(calibration.CalibrationError) as err:
        calibration.resolve_material({"from": str(d), "depth_friction": "floor"})
    assert err.value.key == "material.depth_friction"
