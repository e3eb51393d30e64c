"""The stress update of docs/numerics.md against closed forms and numerical roots.

References: Dunatunga & Kamrin (2015), J. Fluid Mech. 779:483 (mu(I) with a critical density);
Jop, Forterre & Pouliquen (2006), Nature 441:727 (mu(I)).
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from helpers import invariants
from mpm import _core
from mpm.config import Material
from mpm.materials import material_settings

MAT = Material()
DT = 3e-6


def settings(model="mu_i", **kw):
    s = material_settings(Material(model=model, **kw)) | {"dt": DT}
    return s


def update(stress, L, rho=1500.0, hoop=0.0, model="mu_i", dt=DT, **kw):
    stress = np.atleast_2d(np.asarray(stress, dtype=float)).copy()
    L = np.atleast_2d(np.asarray(L, dtype=float))
    n = len(stress)
    _core.stress_update(stress, np.array(np.broadcast_to(L, (n, 4))),
                        np.full(n, hoop), np.full(n, rho), settings(model, **kw) | {"dt": dt})
    return stress


def test_return_map_equals_root_of_implicit_equation():
    """tau = tau_tr - G dt gdot = p mu(I(gdot)): solve for gdot with brentq, compare."""
    rng = np.random.default_rng(5)
    p0 = rng.uniform(200, 5000, 200)
    base = np.column_stack([-p0, -p0, np.zeros(200), -p0])
    L = np.column_stack([rng.normal(0, 0.5, 200), rng.uniform(200, 3000, 200),
                         rng.uniform(0, 2000, 200), rng.normal(0, 0.5, 200)])
    base[:, 2] = 0.35 * p0                       # near the yield surface already
    trial = update(base, L, model="elastic")
    result = update(base, L)
    p, dev, tau_tr = invariants(trial)
    G, xi, mu_s, mu_2 = MAT.shear_modulus, MAT.xi, MAT.mu_s, MAT.mu_2
    flowing = tau_tr > mu_s * p
    assert flowing.sum() > 150
    for i in np.flatnonzero(flowing):
        def residual(gdot):
            mu = mu_s + (mu_2 - mu_s) / (xi * np.sqrt(p[i]) / gdot + 1.0)
            return tau_tr[i] - G * DT * gdot - p[i] * mu
        gdot = brentq(residual, 1e-300, tau_tr[i] / (G * DT), xtol=1e-300, rtol=1e-15, maxiter=500)
        tau = tau_tr[i] - G * DT * gdot
        expect = tau / tau_tr[i] * dev[i]
        expect[[0, 1, 3]] -= p[i]
        assert_allclose(result[i], expect, rtol=1e-9, atol=1e-9 * p[i])
        assert mu_s * p[i] <= tau <= mu_2 * p[i]
    # the closed form of docs/numerics.md written out once more
    i = np.flatnonzero(flowing)[0]
    S0, S2, alpha = mu_s * p[i], mu_2 * p[i], G * xi * DT * np.sqrt(p[i])
    b = alpha + S2 - tau_tr[i]
    B = (-b + np.sqrt(b * b + 4 * alpha * (tau_tr[i] - S0))) / 2
    assert_allclose(invariants(result[i:i + 1])[2][0], tau_tr[i] - B, rtol=1e-12)


def test_elastic_below_mu_s_p():
    p = 1000.0
    s = np.array([-p, -p, 0.2 * p, -p])          # tau = 0.2 p < mu_s p
    L = np.array([0.1, 5.0, 0.0, -0.1])
    assert_allclose(update(s, L), update(s, L, model="elastic"), rtol=1e-15)
    p_, _, tau = invariants(update(s, L))
    assert tau[0] < MAT.mu_s * p_[0]


def test_stress_free_below_critical_density():
    s = np.array([-800.0, -1000.0, 100.0, -900.0])
    L = np.array([1.0, 2.0, 0.5, -1.0])
    assert np.all(update(s, L, rho=MAT.critical_density - 0.01) == 0.0)
    assert np.any(update(s, L, rho=MAT.critical_density + 0.01) != 0.0)


@pytest.mark.parametrize("model", ["mu_i", "drucker_prager"])
def test_stress_free_for_tensile_trial_pressure(model):
    s = np.array([50.0, 20.0, 300.0, 10.0])       # p < 0: tension
    out = update(s, np.zeros(4), model=model)
    assert np.all(out == 0.0) and np.all(np.isfinite(out))
    zero_p = update(np.array([1.0, -2.0, 5.0, 1.0]), np.zeros(4), model=model)  # p = 0 exactly
    assert np.all(zero_p == 0.0)


def test_drucker_prager_returns_to_the_cone():
    p = 1000.0
    s = np.array([-p, -p, 0.9 * p, -p])
    out = update(s, np.zeros(4), model="drucker_prager", friction=0.5)
    p_, _, tau = invariants(out)
    assert_allclose(p_, p, rtol=1e-14)
    assert_allclose(tau, 0.5 * p, rtol=1e-14)


@pytest.mark.parametrize("model", ["elastic", "mu_i"])
def test_rigid_rotation_is_objective(model):
    """Spin only (v = omega x r): zero stress stays zero, and a stress rotates with the body
    (Jaumann rate) keeping p and tau to O(dt), its components matching R s R^T."""
    omega, steps, dt = 50.0, 4000, 1e-5          # 2 rad of rotation
    L = np.array([0.0, -omega, omega, 0.0])       # L_xy = dvx/dy = -omega, L_yx = omega
    s = np.zeros((1, 4))
    for _ in range(200):
        s = update(s, L, model=model, dt=dt)
    assert np.all(s == 0.0)
    s0 = np.array([[-1200.0, -800.0, 150.0, -1000.0]])
    s = s0.copy()
    for _ in range(steps):
        s = update(s, L, model=model, dt=dt)
    th = omega * steps * dt
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    S0 = np.array([[s0[0, 0], s0[0, 2]], [s0[0, 2], s0[0, 1]]])
    S = R @ S0 @ R.T
    expect = np.array([S[0, 0], S[1, 1], S[0, 1], s0[0, 3]])
    # forward-Euler Jaumann rotation: relative error of order omega dt * theta
    assert_allclose(s[0], expect, rtol=0, atol=2e-2 * np.abs(s0).max())
    p0, _, tau0 = invariants(s0)
    p1, _, tau1 = invariants(s)
    assert_allclose(p1, p0, rtol=1e-12)
    assert_allclose(tau1, tau0, rtol=2e-2)
