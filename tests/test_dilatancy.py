"""The dilatant mu(I) (material.dilatancy; mpm/src/constitutive.h 8.): its return against the
numpy twin to round-off on both sides of the steady density, the plain mu(I) at K = 0, and a
pure-shear stress path against the closed forms of Roux & Radjai's law: at the steady volume
fraction phi_eq(I) it carries mu(I) p at a constant pressure, denser it carries
(mu(I) + K (phi - phi_eq(I))) p and, held at constant volume, its pressure rises at the
elastic response to the dilation it is denied, K_bulk tan(psi) gdot (Reynolds' dilatancy).
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import invariants, trial_stresses
from mpm import _core, calibration
from mpm import _reference as ref
from mpm.config import CaseError, Material
from mpm.materials import material_settings

# the default DEM grains' calibration (dem_reference/data/calibration_default): mu(I), and
# phi_eq(I) = 0.5545 - 0.1163 I of its steady flows
MU_S, MU_2, XI, PHI_C, B, RHO_S, D = 0.5025, 0.9237, 10.907, 0.5545, 0.1163, 2450.0, 0.002
DT = 2e-6


def _material(**kw):
    base = dict(mu_s=MU_S, mu_2=MU_2, xi=XI, density=1377.0, critical_density=PHI_C * RHO_S,
                grain_diameter=D, grain_density=RHO_S, dilatancy=4.0, dilatancy_phi_c=PHI_C,
                dilatancy_phi_slope=B, loose_fraction=0.45)
    return Material(**{**base, **kw})


def _settings(**kw):
    return material_settings(_material(**kw)) | {"dt": DT}


@pytest.mark.parametrize("contracts", [True, False])
@pytest.mark.parametrize("shape", ["circle", "mohr_coulomb"])
def test_return_matches_twin(contracts, shape):
    """Every branch (stress-free by density and by pressure, elastic, flowing denser and looser
    than phi_eq) against the twin, which solves the scalar equation by bisection."""
    rng = np.random.default_rng(5)
    n = 6000
    s = _settings(dilatancy_contracts=contracts, yield_shape=shape)
    stress = trial_stresses(rng, n, MU_2, top=1.0)
    L = rng.normal(scale=20.0, size=(n, 4))
    hoop = rng.normal(scale=2.0, size=n) * (rng.random(n) < 0.3)
    rho = RHO_S * rng.uniform(0.43, 0.58, n)
    want = ref.stress_update(stress, L, hoop, rho, s)
    got = stress.copy()
    _core.stress_update(got, L, hoop, rho, s)
    assert_allclose(got, want, rtol=1e-9, atol=1e-7 * np.abs(want).max())
    free = np.all(got == 0.0, axis=1)
    assert 300 < free.sum() < n - 3000
    assert np.sum(~free & (rho < PHI_C * RHO_S)) > 500 and np.sum(~free & (rho > PHI_C * RHO_S)) > 500


def test_zero_coefficient_is_the_plain_law():
    """K = 0 with the stress-free switch at the critical density is the shipped mu(I) to
    round-off (the quadratic of 8. reduces to the closed form of 3.)."""
    rng = np.random.default_rng(8)
    n = 4000
    s = _settings(dilatancy=0.0, loose_fraction=PHI_C)
    plain = material_settings(Material(mu_s=MU_S, mu_2=MU_2, xi=XI, density=1377.0,
                                       critical_density=PHI_C * RHO_S)) | {"dt": DT}
    stress = trial_stresses(rng, n, MU_2, top=1.0)
    L = rng.normal(scale=20.0, size=(n, 4))
    hoop = np.zeros(n)
    rho = RHO_S * rng.uniform(0.54, 0.57, n)
    a, b = stress.copy(), stress.copy()
    _core.stress_update(a, L, hoop, rho, s)
    _core.stress_update(b, L, hoop, rho, plain)
    assert_allclose(a, b, rtol=1e-12, atol=1e-9)


def _pure_shear(s, rho, p0, e, steps, phi0=None):
    """Pure shear D = diag(e, -e, 0) (no spin) at the fixed density rho from the isotropic
    pressure p0: the stress after each step, (steps, 4); with ``phi0`` the packing state
    starts there (dilatancy_volume = "state") and (stress, state) are returned."""
    stress = np.array([[-p0, -p0, 0.0, -p0]])
    g = None if phi0 is None else np.array([phi0])
    L = np.array([[e, 0.0, 0.0, -e]])
    out, gs = np.empty((steps, 4)), np.empty(steps)
    for k in range(steps):
        _core.stress_update(stress, L, np.zeros(1), np.array([rho]), s, g)
        out[k] = stress[0]
        if g is not None:
            gs[k] = g[0]
    return out if g is None else (out, gs)


def _tau_p(stress):
    p, _, tau = invariants(stress)
    return tau, p


def _mu_of_I(i_n):
    i0 = XI * D * math.sqrt(RHO_S)
    return MU_S + (MU_2 - MU_S) * i_n / (i0 + i_n)


@pytest.mark.parametrize("contracts", [True, False])
def test_steady_density_carries_mu_of_I_at_constant_pressure(contracts):
    """At phi = phi_eq(I) of the imposed rate the law is the local mu(I): tau / p = mu(I)
    with I = gdot d / sqrt(p / rho_s), gdot = 2 e in pure shear, and the pressure does not
    move (tan psi = 0)."""
    s = _settings(dilatancy_contracts=contracts)
    p0, e = 800.0, 4.0
    i_n = 2 * e * D / math.sqrt(p0 / RHO_S)
    rho = RHO_S * (PHI_C - B * i_n)
    out = _pure_shear(s, rho, p0, e, 6000)
    tau, p = _tau_p(out[-100:])
    assert_allclose(p, p0, rtol=1e-12)
    assert_allclose(tau / p, _mu_of_I(i_n), rtol=1e-6)


def _law_step(s, tau_prev, p_prev, rho, e, contracts=True):
    """One step of the law written out from its definition (constitutive.h 8.): the trial
    tau_tr = tau + 2 G e dt of pure shear at p_tr = p, the plastic rate gdot from
    tau_tr - G dt gdot = p mu(I, phi) by a root finder, then p = p_tr + K_bulk dt tan(psi)
    gdot and tau = min(tau_tr - G dt gdot, mu p)."""
    from scipy.optimize import brentq
    G, lam, K = s["G"], s["lam"], s["dil_k"]
    tau_tr = tau_prev + 2 * G * e * DT
    phi = rho / RHO_S

    def excess(i_n):
        x = K * (phi - (PHI_C - B * i_n))
        return x if contracts else max(x, 0.0)

    def I_of(g):
        return g * D / math.sqrt(p_prev / RHO_S)

    gdot = brentq(lambda g: tau_tr - G * DT * g - p_prev * (_mu_of_I(I_of(g)) + excess(I_of(g))),
                  0.0, tau_tr / (G * DT), xtol=1e-14, rtol=1e-14)
    i_n = I_of(gdot)
    p = p_prev + (lam + 2 * G / 3) * DT * excess(i_n) * gdot
    return min(tau_tr - G * DT * gdot, (_mu_of_I(i_n) + excess(i_n)) * p), p, excess(i_n)


@pytest.mark.parametrize("dphi, contracts", [(0.002, True), (-0.01, True), (-0.01, False)])
def test_off_the_steady_density_each_step_is_the_law(dphi, contracts):
    """Denser (looser) than phi_eq(I) by dphi, held at constant volume: each step of the flow
    is the law's (friction mu(I) + K (phi - phi_eq(I)), the pressure rising (falling) by
    K_bulk dt tan(psi) gdot: Reynolds' dilatancy and contraction), and the pressure goes to
    the critical state, where phi_eq(I) = phi and the friction is mu(I) again. Without
    contraction the looser packing is the plain mu(I) at a constant pressure."""
    s = _settings(dilatancy_contracts=contracts)
    p0, e = 800.0, 4.0
    I0 = 2 * e * D / math.sqrt(p0 / RHO_S)
    phi = PHI_C - B * I0 + dphi
    tau, p = _tau_p(_pure_shear(s, RHO_S * phi, p0, e, 40000))
    yielded = np.nonzero(np.abs(np.diff(tau)) < 0.9 * 2 * s["G"] * e * DT)[0]
    assert yielded.size > 500, "the packing never yielded"
    signs = []
    for k in (yielded[2] + 1, yielded[6] + 1):
        tau_k, p_k, tan_psi = _law_step(s, tau[k - 1], p[k - 1], RHO_S * phi, e, contracts)
        assert_allclose([tau[k], p[k]], [tau_k, p_k], rtol=1e-9)
        signs.append(np.sign(tan_psi))
    if not contracts and dphi < 0:
        assert_allclose(p, p0, rtol=1e-12)
        assert signs == [0, 0]
        return
    assert signs == [np.sign(dphi)] * 2
    # the critical state at constant volume: I* = (phi_c - phi) / b, p* = rho_s (2 e d / I*)^2
    I_star = (PHI_C - phi) / B
    assert_allclose(p[-1], RHO_S * (2 * e * D / I_star) ** 2, rtol=1e-3)
    assert_allclose(tau[-1] / p[-1], _mu_of_I(I_star), rtol=1e-3)


@pytest.mark.parametrize("kw, key", [
    (dict(dilatancy_phi_slope=None), "material.dilatancy_phi_slope"),
    (dict(loose_fraction=None), "material.loose_fraction"),
    (dict(loose_fraction=0.6), "material.loose_fraction"),
    (dict(dilatancy=-1.0), "material.dilatancy"),
    (dict(model="nonlocal"), "material.dilatancy"),
    (dict(mu_start=0.55), "material.dilatancy"),
    (dict(dilatancy=None), "material.dilatancy_phi_c"),
    (dict(dilatancy_contracts="yes"), "material.dilatancy_contracts"),
    (dict(grain_density=0.0), "material.grain_density"),
    (dict(dilatancy=None, dilatancy_phi_slope=None, loose_fraction=None, dilatancy_phi_c=None,
          dilatancy_volume="state"), "material.dilatancy_volume"),
    (dict(dilatancy=None, dilatancy_phi_slope=None, loose_fraction=None, dilatancy_phi_c=None,
          dilatancy_contracts=False), "material.dilatancy_contracts"),
    (dict(dilatancy_phi_c=0.0), "material.dilatancy_phi_c"),
])
def test_bad_dilatancy_input_names_the_field(kw, key):
    with pytest.raises(CaseError) as err:
        _material(**kw).validate()
    assert err.value.key == key


def test_calibration_sets_the_measured_numbers():
    """``from = "calibration"`` with ``dilatancy`` fills phi_eq(I) from the steady flows' fit,
    the grains' density, and the loosest steady flow as the stress-free fraction; those
    measured numbers are refused beside ``from``."""
    import json
    rec = json.loads((calibration.SHIPPED / "calibration.json").read_text())
    out = calibration.resolve_material({"from": "calibration", "dilatancy": 4.0})
    assert out["dilatancy_phi_c"] == rec["fit"]["phi_I"]["phi_c"]
    assert out["dilatancy_phi_slope"] == rec["fit"]["phi_I"]["b"]
    assert out["grain_density"] == rec["grains"]["density"]
    steady = [p["phi"] for p in rec["points"] if p["state"] == "steady"]
    assert out["loose_fraction"] == min(steady)
    Material(**out).validate()
    assert "dilatancy_phi_c" not in calibration.resolve_material({"from": "calibration"})
    for key in ("dilatancy_phi_slope", "grain_density"):
        with pytest.raises(calibration.CalibrationError) as err:
            calibration.resolve_material({"from": "calibration", "dilatancy": 4.0, key: 0.1})
        assert err.value.key == f"material.{key}"


def test_packing_state_softens_at_constant_pressure_to_the_steady_law():
    """With the packing as a state (the continuum isochoric), a settled packing denser than
    phi_eq(I) is sheared at a constant pressure: each step is the law written out (friction
    mu(I) + K (g - phi_eq(I))_+, g relaxing by -g tan(psi) gdot dt), g falls to phi_eq(I) of
    the flow and the friction to mu(I)."""
    from scipy.optimize import brentq
    s = _settings(dilatancy_volume="state", dilatancy_contracts=False, loose_fraction=None)
    G, K = s["G"], s["dil_k"]
    p0, e, phi0 = 800.0, 4.0, 0.562
    out, gs = _pure_shear(s, 1377.0, p0, e, 250000, phi0)   # 4 strain units
    tau, p = _tau_p(out)
    assert_allclose(p, p0, rtol=1e-10)   # unmoved but for round-off over 250,000 steps
    yielded = np.nonzero(np.abs(np.diff(tau)) < 0.9 * 2 * G * e * DT)[0]
    assert yielded.size > 1000
    for k in (yielded[2] + 1, yielded[50] + 1, yielded[500] + 1):
        tau_tr, g = tau[k - 1] + 2 * G * e * DT, gs[k - 1]

        def excess(gdot):
            return K * max(0.0, g - (PHI_C - B * gdot * D / math.sqrt(p0 / RHO_S)))

        def law(gdot):
            return _mu_of_I(gdot * D / math.sqrt(p0 / RHO_S)) + excess(gdot)

        gdot = brentq(lambda x: tau_tr - G * DT * x - p0 * law(x), 0.0, tau_tr / (G * DT),
                      xtol=1e-14, rtol=1e-14)
        assert_allclose([tau[k], gs[k]], [p0 * law(gdot), g * (1 - DT * excess(gdot) * gdot)],
                        rtol=1e-9)
    assert gs[yielded[2]] > PHI_C
    I_flow = 2 * e * D / math.sqrt(p0 / RHO_S)
    assert_allclose(gs[-1], PHI_C - B * I_flow, rtol=1e-4)
    assert_allclose(tau[-1] / p[-1], _mu_of_I(I_flow), rtol=1e-4)


def test_packing_state_needs_its_array_and_no_loose_fraction():
    s = _settings(dilatancy_volume="state", loose_fraction=None)
    stress = np.array([[-800.0, -800.0, 0.0, -800.0]])
    with pytest.raises(ValueError, match="state array"):
        _core.stress_update(stress, np.zeros((1, 4)), np.zeros(1), np.array([1377.0]), s)
    with pytest.raises(CaseError) as err:
        _material(dilatancy_volume="state").validate()
    assert err.value.key == "material.loose_fraction"
    with pytest.raises(CaseError) as err:
        _material(dilatancy_volume="volume").validate()
    assert err.value.key == "material.dilatancy_volume"
    out = calibration.resolve_material({"from": "calibration", "dilatancy": 4.0,
                                        "dilatancy_volume": "state"})
    assert "loose_fraction" not in out
    Material(**out).validate()


def test_linear_pressure_is_refused_and_kernel_errors_carry_numbers():
    """The linear pressure fit caps the friction at mu_2 (pressure.c), so it is refused with the
    dilatant law; the kernel's own check names its numbers (no literal %g)."""
    from mpm.config import case_from_dict
    with pytest.raises(CaseError) as err:
        case_from_dict({"material": {"from": "calibration", "dilatancy": 4.0},
                        "solver": {"pressure": "linear"}})
    assert err.value.key == "solver.pressure"
    s = _settings() | {"dil_b": -1.0}
    with pytest.raises(ValueError) as err:
        _core.stress_update(np.zeros((1, 4)), np.zeros((1, 4)), np.zeros(1), np.ones(1), s)
    assert "%g" not in str(err.value) and "-1" in str(err.value)
