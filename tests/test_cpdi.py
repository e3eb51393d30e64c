"""CPDI1 shape functions (Sadeghirad, Brannon & Burghardt 2011), mpm/src/shape.h: the particle
domain x_p + F [-l, l]^2 carried by the tracked deformation gradient, S_Ip = 1/4 sum_c
N_I(x_c) over its corners. The weights against closed forms and their numpy twin at random
F, P2G and G2P against their twins, and the solver with them: free fall, translation across
cells, conservation, the elastic bar's period, domains that leave the grid or invert, and
the refused forms (APIC, nonlocal). The r-z form: tests/test_cpdi_axisym.py.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import assert_free_fall, assert_shape_selectable, bar_period, cpdi_twin_errors, launch_pulse, pulse_speed
from mpm import Particles, Simulation, _core, block, case_from_dict, make_grid
from mpm import _reference as ref
from mpm.config import CPDI_MAX_ASPECT, CaseError, Material
from mpm.solver import SimulationError

G = 9.81
H = 0.01          # cell size [m] of the small grids
LP = H / 4        # half-width of the undeformed domain: 2 x 2 particles per cell


def _grid(lp=LP, length=0.3, height=0.2, aspect=CPDI_MAX_ASPECT):
    return make_grid("cpdi", "plane", H, length, height, half_width=lp, cpdi_max_aspect=aspect)


def _sim(p, *, material=None, dt=None, lp=LP, length=0.3, height=0.2, aspect=CPDI_MAX_ASPECT, **kw):
    grid = _grid(lp, length, height, aspect)
    material = material or Material()
    dt = dt or 0.4 * H / material.p_wave_speed
    return Simulation(grid, p, material, dt=dt, **kw)


def _random_F(rng, n, spread=0.8, min_det=0.05):
    """n random deformation gradients I + spread * normal, det F >= min_det (columns
    flipped or redrawn), the fifth entry 1."""
    A = np.eye(2) + spread * rng.normal(size=(n, 2, 2))
    A[np.linalg.det(A) < 0, :, 0] *= -1
    bad = np.linalg.det(A) < min_det
    A[bad] = np.eye(2)
    F = np.ones((n, 5))
    F[:, :4] = A.reshape(-1, 4)
    return F


def _cloud(rng, n, grid, spread=0.8):
    lo = np.array([8 * grid.h, 8 * grid.h])
    hi = np.array([grid.length - 8 * grid.h, grid.height - 8 * grid.h])
    x = lo + (hi - lo) * rng.random((n, 2))
    F = _random_F(rng, n, spread)
    J = np.linalg.det(F[:, :4].reshape(-1, 2, 2))
    vol0 = 4 * LP ** 2 * np.ones(n)
    return Particles(x=x, v=rng.normal(size=(n, 2)), stress=rng.normal(scale=1e3, size=(n, 4)),
                     mass=1500 * vol0, vol0=vol0, J=J, F=F)


def _node_xy(grid, node):
    return np.stack([grid.ox + (node % grid.nx) * grid.h, grid.oy + (node // grid.nx) * grid.h],
                    axis=-1)


def _hat(u):
    return np.maximum(1 - np.abs(u), 0.0)


# ---- the weights ---------------------------------------------------------------------------

def _bounded(F, aspect):
    """How many of the deformation gradients F (n,5) have an aspect ratio (l1 / l2, their
    singular values) past ``aspect``: the domains the bound reshapes."""
    sv = np.linalg.svd(F[:, :4].reshape(-1, 2, 2), compute_uv=False)
    return int(np.sum(sv[:, 0] > aspect * sv[:, 1]))


@pytest.mark.parametrize("aspect", [math.inf, CPDI_MAX_ASPECT, 1.0])
def test_weights_at_random_F_partition_unity_reproduce_linear_and_match_twin(aspect):
    """1000 particles, F = I + 2 N(0, 1) (det F >= 0.05; domains up to 5+ cells across),
    unbounded (CPDI1), with the default bound on the domains' aspect ratio (4: 426 of the
    1000 reshaped) and with the tightest (1: every domain a square of its area, 987 reshaped,
    the other 13 drawn as F = I):
    sum_I S_Ip = 1 (2e-15: sums of four corner partitions), sum_I grad S_Ip = 0 (1e-11 of
    |grad S| ~ 1 / (4 l det F) h: the g_c cancel in pairs), sum_I S_Ip x_I = x_p (1e-15 m)
    and sum_I x_I (x) grad S_Ip = I (1e-11: the same round-off times x_I / h ~ 30), and
    the C weights equal the numpy twin's (written from the boundary integral, not from
    shape.h's corner vectors) to round-off: the weights 1e-14 (grid coordinates ~ 30
    carry 4e-15 each), the gradients 1e-12 of their largest."""
    rng = np.random.default_rng(11)
    grid = _grid(aspect=aspect)
    p = _cloud(rng, 1000, grid, spread=2.0)
    assert _bounded(p.F, aspect) == {math.inf: 0, CPDI_MAX_ASPECT: 426, 1.0: 987}[aspect]
    s = {**grid.settings(), "transfer": _core.TRANSFER_FLIP}
    node, w, dw = _core.cpdi_weights(p.x, p.F, s)
    rnode, rw, rdw = ref.cpdi_weights(p.x, p.F, s)
    assert np.array_equal(node, rnode)
    assert_allclose(w, rw, rtol=0, atol=1e-14)
    assert np.abs(dw - rdw).max() < 1e-12 * np.abs(dw).max()
    assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=2e-15)
    scale = np.abs(dw).sum(axis=1).max()
    assert np.abs(dw.sum(axis=1)).max() < 1e-13 * scale
    X = _node_xy(grid, node)
    assert_allclose(np.einsum("pk,pkd->pd", w, X), p.x, rtol=0, atol=1e-15)
    assert_allclose(np.einsum("pka,pkb->pab", X, dw), np.broadcast_to(np.eye(2), (1000, 2, 2)),
                    rtol=0, atol=1e-11)
    spans = np.ptp(X[..., 0], axis=1) / H
    print(f"node span of the stencils: up to {spans.max():.0f} cells")
    assert spans.max() >= {math.inf: 5, CPDI_MAX_ASPECT: 4, 1.0: 3}[aspect]   # large domains


@pytest.mark.parametrize("stretch,rotated,aspect,half", [
    ((1.0, 1.0), False, math.inf, (1.0, 1.0)),
    ((2.7, 0.4), False, math.inf, (2.7, 0.4)),
    ((0.3, 3.5), False, math.inf, (0.3, 3.5)),
    ((2.7, 0.4), False, 8.0, (2.7, 0.4)),                            # aspect 6.75: within
    ((2.7, 0.4), False, 4.0, (math.sqrt(1.08 * 4), math.sqrt(1.08 / 4))),
    ((0.3, 3.5), True, 4.0, (math.sqrt(1.05 / 4), math.sqrt(1.05 * 4))),
    ((8.0, 0.125), True, 4.0, (2.0, 0.5)),
    ((1.5, 1.0), False, 1.0, (math.sqrt(1.5), math.sqrt(1.5))),
])
def test_stretched_square_is_the_product_of_two_point_averages(stretch, rotated, aspect, half):
    """F = diag(a, b), or diag(a, b) Q with Q the quarter turn (F = [[0, -a], [b, 0]]: polar
    rotation Q, the same rectangle): the domain is the rectangle x_p +- (a l, b l), or under
    the aspect bound (a / b or b / a past it) the rectangle of the same area and axes whose
    half-widths are sqrt(ab A) l along the longer side and sqrt(ab / A) l along the shorter
    (``half``, in units of l, worked by hand: 8 x 0.125 at A = 4 gives 2 x 0.5). The weight
    is the product of the hat's two-point averages, S = 1/2 (N(x - a' l) + N(x + a' l))
    times 1/2 (N(y - b' l) + N(y + b' l)), its x-gradient (N(x + a' l) - N(x - a' l)) / 2 a' l
    times the y-average (the corner formulas for a rectangle). Per node, summed over the
    corners that reach it, to 1e-14 (weights: grid coordinates ~ 20 carry 4e-15 each) and
    1e-12 / h (gradients)."""
    a, b = stretch
    rng = np.random.default_rng(3)
    grid = _grid(aspect=aspect)
    n = 300
    x = np.column_stack([0.08 + 0.1 * rng.random(n), 0.08 + 0.05 * rng.random(n)])
    F = np.zeros((n, 5))
    if rotated:
        F[:, 1], F[:, 2] = -a, b
    else:
        F[:, 0], F[:, 3] = a, b
    F[:, 4] = 1.0
    a, b = half
    s = {**grid.settings(), "transfer": _core.TRANSFER_FLIP}
    node, w, dw = _core.cpdi_weights(x, F, s)
    for k in range(n):
        u, inv = np.unique(node[k], return_inverse=True)
        S = np.zeros(len(u))
        dS = np.zeros((len(u), 2))
        np.add.at(S, inv, w[k])
        np.add.at(dS, inv, dw[k])
        xi = (x[k, 0] - _node_xy(grid, u)[:, 0]) / H           # x_p - x_I in cells
        yi = (x[k, 1] - _node_xy(grid, u)[:, 1]) / H
        al, bl = a * LP / H, b * LP / H
        avg_x = 0.5 * (_hat(xi - al) + _hat(xi + al))
        avg_y = 0.5 * (_hat(yi - bl) + _hat(yi + bl))
        assert_allclose(S, avg_x * avg_y, rtol=0, atol=1e-14)
        gx = (_hat(xi + al) - _hat(xi - al)) / (2 * al) * avg_y / H
        gy = (_hat(yi + bl) - _hat(yi - bl)) / (2 * bl) * avg_x / H
        assert_allclose(dS[:, 0], gx, rtol=0, atol=1e-12 / H)
        assert_allclose(dS[:, 1], gy, rtol=0, atol=1e-12 / H)


def test_inverted_domain_gives_finite_weights():
    """det F <= 0 (a collapsed or inverted domain): the weights stay a partition of unity
    and the gradients are zero (1 / A taken as 0), never NaN; the step loop refuses such a
    particle (test_inverted_domain_stops_the_run)."""
    grid = _grid()
    x = np.array([[0.1, 0.1], [0.1, 0.1]])
    F = np.array([[1.0, 2.0, 0.5, 1.0, 1.0], [-1.0, 0.0, 0.0, 1.0, 1.0]])   # det 0 and -1
    node, w, dw = _core.cpdi_weights(x, F, {**grid.settings(), "transfer": _core.TRANSFER_FLIP})
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(dw))
    assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=2e-15)
    assert np.all(dw == 0.0)


# ---- P2G and G2P against their twins --------------------------------------------------------

def _kernel_sim(threads=1, sort_every=50, spread=0.5, n=600):
    rng = np.random.default_rng(23)
    grid = _grid()
    p = _cloud(rng, n, grid, spread)
    return Simulation(grid, p, Material(), dt=0.4 * H / Material().p_wave_speed, gate_x=0.15,
                      base="coulomb", base_friction=0.4, threads=threads, sort_every=sort_every)


def test_p2g_matches_twin_conserves_and_threads_agree():
    """CPDI P2G of 600 particles at random F (I + 0.5 N; 132 of them past the default
    aspect bound and reshaped, so the twin's SVD form checks shape.h's closed form): the
    grid equals the twin's node-by-node sums (1e-12, the tests/test_kernels.py bound for the
    B-splines); mass (1e-14) and momentum (1e-13) kept; the internal forces sum to zero,
    only gravity left (1e-13 of their scale); two threads give one thread's grid (1e-13:
    summation order)."""
    s = _kernel_sim()
    p = s.particles
    _core.p2g(p.as_tuple(), s.g_node, s.g_work, s.settings)
    assert_allclose(s.g_node, ref.cpdi_p2g(p.as_tuple(), s.settings), rtol=1e-12, atol=1e-12)
    assert_allclose(s.g_node[:, 0].sum(), p.mass.sum(), rtol=1e-14)
    assert_allclose(s.g_node[:, 1:3].sum(axis=0), (p.mass[:, None] * p.v).sum(axis=0),
                    rtol=1e-13, atol=1e-13)
    weight = np.array([0.0, -p.mass.sum() * s.settings["gravity"]])
    scale = np.abs(s.g_node[:, 3:5]).sum()
    assert_allclose((s.g_node[:, 3:5].sum(axis=0) - weight) / scale, 0.0, atol=1e-13)
    one = s.g_node.copy()
    work = np.zeros(s.grid.n_nodes * _core.G_NF)
    _core.p2g(p.as_tuple(), s.g_node, work, {**s.settings, "threads": 2})
    assert_allclose(s.g_node, one, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("model", ["elastic", "mu_i", "drucker_prager"])
def test_g2p_matches_twin(model):
    """CPDI G2P after a P2G and grid update (mu(I) cloud, random F): positions, velocities,
    J and F equal the twin's to 1e-12 (relative) and the stress to 1e-9 of its scale (the
    return maps amplify round-off, test_kernels.py's bound for the B-splines)."""
    from mpm.materials import MATERIALS
    s = _kernel_sim()
    s.settings["model"] = MATERIALS[model]
    _core.p2g(s.particles.as_tuple(), s.g_node, s.g_work, s.settings)
    _core.grid_update(s.g_node, s.settings, 0.0)
    before = tuple(a.copy() for a in s.particles.as_tuple())
    x, v, stress, J, F = ref.cpdi_g2p(before, s.g_node, s.settings)
    status, bad = _core.g2p(s.particles.as_tuple(), s.g_node, s.settings)
    assert status == _core.STATUS_OK
    p = s.particles
    assert_allclose(p.x, x, rtol=1e-12, atol=1e-15)
    assert_allclose(p.v, v, rtol=1e-12, atol=1e-12)
    assert_allclose(p.J, J, rtol=1e-12)
    assert_allclose(p.F, F, rtol=1e-12, atol=1e-14)
    assert np.abs(p.stress - stress).max() <= 1e-9 * np.abs(stress).max()


def test_step_loop_threads_and_sorting_agree():
    """40 CPDI steps of the random cloud (mu(I), Coulomb base, gate, F = I + 0.3 N at the
    start): unsorted on one thread, sorted on one and on two threads give the same
    particles to 1e-11 of each field's largest value (the bound of test_step_loop.py), F
    included: the boxes that bound the scatter hold every corner's stencil."""
    runs = []
    for threads, sort_every in ((1, 0), (1, 10), (2, 10)):
        s = _kernel_sim(threads, sort_every, spread=0.3)
        s.advance(40)
        runs.append(s.particles)
    for other in runs[1:]:
        for name in ("x", "v", "stress", "F"):
            a, b = getattr(other, name), getattr(runs[0], name)
            assert np.abs(a - b).max() <= 1e-11 * np.abs(b).max(), name


@pytest.mark.parametrize("threads,sort_every", [(1, 0), (2, 3)])
@pytest.mark.parametrize("order", ["usl", "musl", "usf"])
def test_step_loop_equals_its_numpy_twin(order, threads, sort_every):
    """Eight CPDI steps of the C loop (mu(I), Coulomb base, gate, F = I + 0.3 N, 17 of the 600
    domains past the default aspect bound; boxed, and
    sorted every 3 steps on two threads) against eight steps of the twin mpm/_reference.py
    cpdi_step (USL: the modified update): the same to 1e-10 of each field's largest value,
    test_step_orders.py's bound (the nodal sums are added in another order)."""
    errors = cpdi_twin_errors(_kernel_sim(threads, sort_every, spread=0.3),
                              _kernel_sim(spread=0.3), order)
    for field, err in errors.items():
        assert err <= 1e-10, field


# ---- the solver ----------------------------------------------------------------------------

@pytest.mark.parametrize("order", ["usl", "musl", "usf"])
def test_free_fall_to_round_off(order):
    """A stress-free block falling under gravity, away from every wall, in each step order:
    v = -g t and y = y0 - g dt^2 k (k + 1) / 2 (symplectic Euler) to 1e-12; the stress stays
    below 1e-9 Pa and F = I to 1e-12 (a uniform grid velocity has zero gradient:
    sum_I grad S_Ip = 0)."""
    p = block(0.1, 0.1, 0.05, 0.05, 2 * LP, 1500.0)
    y0 = p.x[:, 1].copy()
    sim = _sim(p, height=0.3, gate_x=math.inf, base="free-slip", step_order=order)
    assert_free_fall(sim, p, y0, G)
    assert_allclose(p.F[:, :4], np.tile([1.0, 0.0, 0.0, 1.0], (p.n, 1)), rtol=0, atol=1e-12)


def test_translation_across_cells_is_stable_for_2000_steps():
    """An elastic block at 1 m/s through 2000 steps (3.5 cells), no gravity, no wall: it
    stays stress-free (|sigma| < 1e-6 Pa against rho c v = 1.7e5 Pa), rigid (x0 + v t to
    1e-12 m) and undeformed (F = I to 1e-12), through USL's modified update (mpm/src/step.c)
    and in plain USL alike (measured before CPDI took the modified update: the same
    bounds)."""
    mat = Material(model="elastic", youngs_modulus=2e7, poisson_ratio=0.3, density=1500.0)
    p = block(0.05, 0.05, 0.05, 0.05, 2 * LP, 1500.0)
    p.v[:, 0] = 1.0
    x0 = p.x.copy()
    sim = _sim(p, material=mat, gravity=0.0, gate_x=math.inf)
    sim.advance(2000)
    assert sim.t * 1.0 > 3 * H
    assert np.all(np.isfinite(p.stress))
    assert np.abs(p.stress).max() < 1e-6
    assert_allclose(p.x, x0 + np.array([sim.t, 0.0]), rtol=0, atol=1e-12)
    assert_allclose(p.F[:, :4], np.tile([1.0, 0.0, 0.0, 1.0], (p.n, 1)), rtol=0, atol=1e-12)


def test_momentum_conserved_over_steps():
    """A cloud at random F and velocities (mu(I)), no gravity, no wall in reach: 50 steps
    keep the total momentum to 1e-12 of sum m |v| (the internal forces sum to zero) and
    det F = J to 1e-12 (the same increment)."""
    rng = np.random.default_rng(5)
    grid = _grid()
    p = _cloud(rng, 400, grid, spread=0.3)
    p.stress[:] = 0.0
    p.v[:] *= 0.01
    sim = _sim(p, gravity=0.0, gate_x=math.inf, base="free-slip")
    mom = (p.mass[:, None] * p.v).sum(axis=0)
    scale = np.abs(p.mass[:, None] * p.v).sum()
    sim.advance(50)
    assert np.abs(p.stress).max() > 0.0
    assert_allclose((p.mass[:, None] * p.v).sum(axis=0), mom, rtol=0, atol=1e-12 * scale)
    assert_allclose(np.linalg.det(p.F[:, :4].reshape(-1, 2, 2)), p.J, rtol=1e-12)


def test_bounded_domains_conserve_mass_and_momentum():
    """A block sheared to F = [[1, 6], [0, 1]] (aspect ratio 38: every domain past the default
    bound of 4, reshaped to 2 l x l / 2 along the shear's principal axes), random velocities
    and stresses (mu(I)), no gravity, no wall in reach: 50 steps keep the domains bounded,
    the grid mass equal to the particles' (1e-14, relative) and the total momentum to 1e-12
    of sum m |v| (the bounded gradients still sum to zero at every particle), with det F = J
    to 1e-12 (p_F itself is not bounded)."""
    rng = np.random.default_rng(7)
    p = block(0.1, 0.08, 0.05, 0.05, 2 * LP, 1500.0)
    p.F[:, 1] = 6.0
    p.v[:] = 0.01 * rng.normal(size=p.v.shape)
    p.stress[:] = rng.normal(scale=1e2, size=p.stress.shape)
    sim = _sim(p, gravity=0.0, gate_x=math.inf, base="free-slip")
    assert _bounded(p.F, CPDI_MAX_ASPECT) == p.n
    mom = (p.mass[:, None] * p.v).sum(axis=0)
    scale = np.abs(p.mass[:, None] * p.v).sum()
    sim.advance(50)
    assert _bounded(p.F, CPDI_MAX_ASPECT) == p.n
    assert_allclose((p.mass[:, None] * p.v).sum(axis=0), mom, rtol=0, atol=1e-12 * scale)
    assert_allclose(np.linalg.det(p.F[:, :4].reshape(-1, 2, 2)), p.J, rtol=1e-12)
    sim.g_node[:] = 0.0
    _core.p2g(p.as_tuple(), sim.g_node, sim.g_work, sim.settings)
    assert_allclose(sim.g_node[:, 0].sum(), p.mass.sum(), rtol=1e-14)


def test_elastic_bar_period():
    """Fixed-free plane-strain bar in its first mode (tests/helpers.bar_period: h = L / 40,
    2 x 2 particles per cell, l = h / 4): period 4 L / c within 1.5e-3, the bound of the
    linear, quadratic and uGIMP shapes (tests/test_physics.py, test_gimp.py)."""
    measured, period = bar_period("cpdi")
    print(f"cpdi bar period error {measured / period - 1:.3e}")
    assert_allclose(measured, period, rtol=1.5e-3)


def test_elastic_wave_speed():
    """A compression pulse in a long plane-strain bar (free ends, no gravity; test_gimp.py's
    set-up): the centroid of sigma_xx^2 moves at the bar speed c = sqrt(E / ((1 - nu^2) rho))
    within 2 % over 0.6 of the bar's length (the dispersion of a pulse a few cells wide; the
    bound of uGIMP's test)."""
    E, nu, rho, L = 2e7, 0.3, 1500.0, 1.0
    mat = Material(model="elastic", youngs_modulus=E, poisson_ratio=nu, density=rho)
    p = block(0.0, 0.05, L, 2 * H, 2 * LP, rho)
    c = math.sqrt(E / ((1 - nu ** 2) * rho))
    launch_pulse(p, rho, c, nu)
    sim = _sim(p, material=mat, length=1.2, height=0.12, gravity=0.0,
               dt=0.2 * H / mat.p_wave_speed, flip=1.0, gate_x=math.inf)
    speed = pulse_speed(p, sim, 0.6 * L, c)
    print(f"cpdi pulse speed / c = {speed / c:.4f}")
    assert_allclose(speed, c, rtol=0.02)


def test_domain_past_the_grid_stops_the_run():
    """A particle whose domain reaches past the grid's nodes (F_xx = 60 unbounded, or F = 60 I
    within the default bound: a domain 30 cells long, centred 10 cells from the wall) is
    refused before any scatter, as having left the grid, with its index; nothing is written
    out of bounds (the grid stays zero)."""
    for aspect, F_yy in ((math.inf, 1.0), (CPDI_MAX_ASPECT, 60.0)):
        p = block(0.1, 0.05, 0.02, 0.02, 2 * LP, 1500.0)
        p.F[3, 0], p.F[3, 3] = 60.0, F_yy
        p.J[3] = 60.0 * F_yy
        sim = _sim(p, gate_x=math.inf, aspect=aspect)
        with pytest.raises(SimulationError, match="particle 3 left the grid"):
            sim.advance(1)
        assert np.all(sim.g_node == 0.0)


def test_aspect_bound_keeps_the_domain_inside():
    """The same particle (F_xx = 60) under the default bound: its domain is the rectangle of
    the same area with half-widths sqrt(240) l and sqrt(1 / 15) l (7.7 cells long, not 30),
    which stays on the grid, and the step runs."""
    p = block(0.1, 0.05, 0.02, 0.02, 2 * LP, 1500.0)
    p.F[3, 0] = 60.0
    p.J[3] = 60.0
    sim = _sim(p, gate_x=math.inf)
    sim.advance(1)
    assert np.all(np.isfinite(p.x)) and np.all(np.isfinite(p.stress))


def test_domain_that_grows_past_the_grid_stops_the_run():
    """G2P on a grid velocity v_I = L x_I with dt L_xx = 199 (F_xx becomes 200: unbounded
    domains 100 cells long on a 34-node grid): the update reports STATUS_LEFT_GRID for the
    first particle, every value finite (the P2G that would have scattered it never runs)."""
    p = block(0.1, 0.05, 0.02, 0.02, 2 * LP, 1500.0)
    sim = _sim(p, gate_x=math.inf, gravity=0.0, aspect=math.inf)
    grid = sim.grid
    k = np.arange(grid.n_nodes)
    xn = grid.ox + (k % grid.nx) * grid.h
    rate = 199.0 / sim.dt
    sim.g_node[:] = 0.0
    sim.g_node[:, 0] = 1.0
    sim.g_node[:, 1] = rate * (xn - 0.11)
    sim.g_node[:, 3] = sim.g_node[:, 1]
    status, bad = _core.g2p(p.as_tuple(), sim.g_node, {**sim.settings, "model": _core.MODEL_ELASTIC})
    assert status == _core.STATUS_LEFT_GRID and bad == 0
    assert_allclose(p.F[:, 0], 200.0, rtol=1e-12)
    assert np.all(np.isfinite(p.x)) and np.all(np.isfinite(p.stress))


def test_inverted_domain_stops_the_run():
    """det F <= 0 at the start (a flipped domain) is refused as a non-finite state, with its
    index, before the first P2G."""
    p = block(0.1, 0.05, 0.02, 0.02, 2 * LP, 1500.0)
    p.F[2, 0] = -1.0
    sim = _sim(p, gate_x=math.inf)
    with pytest.raises(SimulationError, match="particle 2 reached a non-finite value"):
        sim.advance(1)


def test_settling_soft_column_stress_noise_against_the_other_shapes():
    """benchmarks/shapes.py's soft column (16 cells across L0, elastic, settled from zero
    stress behind the closed gate; rho g H0 / M = 0.2, so it shortens by 11 % and its
    particles cross cells): the standard deviation of sigma_yy about rho g (H0 - Y), relative
    to rho g H0. Measured: linear 0.147, quadratic 0.0171, uGIMP 0.0227, CPDI 0.0156.
    Asserted: CPDI below 0.02 (the quadratic's 0.0171 plus 17 %), at least 5 times below the
    linear spline's, and its shortening within 3 % of the quadratic's (measured -2.0 %: the
    modified update's stiffness, benchmarks/results/shapes.md)."""
    from helpers import load_benchmark
    shapes = load_benchmark("shapes")
    got = {s: shapes.soft_column(s, 16, strain=0.2, t_end=1.5) for s in ("linear", "quadratic", "cpdi")}
    print({s: (round(r["std_sigma_yy"], 4), round(r["shortening"], 4)) for s, r in got.items()})
    assert got["cpdi"]["std_sigma_yy"] < 0.02
    assert got["linear"]["std_sigma_yy"] > 5 * got["cpdi"]["std_sigma_yy"]
    assert_allclose(got["cpdi"]["shortening"], got["quadratic"]["shortening"], rtol=0.03)
    assert got["cpdi"]["shortening"] > 0.05                     # it did compress across cells


# ---- the case file, and the refused forms -----------------------------------------------

def test_refused_forms():
    """APIC and the nonlocal model are not built for CPDI: each refused naming its
    field, by the case (CaseError) and by the Simulation and the C extension (ValueError);
    so is a domain bound below 1 or not a number (inf, unbounded CPDI1, is allowed), or one
    given with another shape."""
    with pytest.raises(CaseError, match="solver.transfer"):
        case_from_dict({"solver": {"shape": "cpdi", "transfer": "apic"}})
    with pytest.raises(CaseError, match="material.model"):
        case_from_dict({"solver": {"shape": "cpdi"}, "material": {"model": "nonlocal"}})
    p = block(0.1, 0.05, 0.02, 0.02, 2 * LP, 1500.0)
    with pytest.raises(ValueError, match="transfer"):
        Simulation(_grid(), p, Material(), dt=1e-5, transfer="apic")
    with pytest.raises(ValueError, match="half_width"):
        make_grid("cpdi", "plane", H, 0.3, 0.2)
    with pytest.raises(ValueError, match="transfer flip"):
        _core.cpdi_weights(p.x, p.F, {**_grid().settings(), "transfer": _core.TRANSFER_APIC})
    with pytest.raises(ValueError, match="lp"):
        _core.cpdi_weights(p.x, p.F, {**_grid().settings(), "transfer": _core.TRANSFER_FLIP,
                                      "lp": 0.0})
    for bad in (0.5, math.nan, "4", True):      # the domain bound: a number >= 1 or inf
        with pytest.raises(CaseError, match="solver.cpdi_max_aspect"):
            case_from_dict({"solver": {"shape": "cpdi", "cpdi_max_aspect": bad}})
    with pytest.raises(CaseError, match="solver.cpdi_max_aspect: applies to shape"):
        case_from_dict({"solver": {"shape": "quadratic", "cpdi_max_aspect": 8.0}})
    with pytest.raises(ValueError, match="cpdi_max_aspect"):
        make_grid("cpdi", "plane", H, 0.3, 0.2, half_width=LP, cpdi_max_aspect=0.9)
    with pytest.raises(ValueError, match="cpdi_aspect"):
        _core.cpdi_weights(p.x, p.F, {**_grid().settings(), "transfer": _core.TRANSFER_FLIP,
                                      "cpdi_aspect": math.nan})
    assert case_from_dict({"solver": {"shape": "cpdi", "cpdi_max_aspect": math.inf}}).solver.cpdi_max_aspect \
        == math.inf


def test_case_file_and_command_line_select_cpdi(tmp_path):
    """solver.shape = "cpdi" from a case file and --shape cpdi on `collapse run` reach the
    solver (run.json's case; the domain half-width is half the particle spacing)."""
    assert_shape_selectable(tmp_path, "cpdi")


@pytest.mark.parametrize("bad", ["0.5", "abc", "nan", "-1"])
def test_command_line_refuses_a_bad_domain_bound(bad, capsys):
    """--cpdi-max-aspect takes the case key's range (a number >= 1 or inf): anything else is
    exit status 2 with one line naming the flag, before any run starts."""
    from comparisons.cli import main
    assert main(["run", "--shape", "cpdi", "--cpdi-max-aspect", bad, "--out", "unused"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cpdi-max-aspect" in err[0] and repr(bad) in err[0]


@pytest.mark.parametrize("geometry,bound", [("plane", "inf"), ("axisym", "2.5")])
def test_command_line_sets_the_domain_bound(tmp_path, geometry, bound):
    """--cpdi-max-aspect A with --shape cpdi reaches the case (run.json) and the grid, in
    plane strain and r-z; given with another shape it is refused (exit 2) naming the key."""
    import json

    from comparisons.cli import main
    out = tmp_path / "run"
    assert main(["run", "--shape", "cpdi", "--cpdi-max-aspect", bound, "--geometry", geometry,
                 "--cells-per-width", "8", "--aspect", "0.5", "--t-end", "0.01",
                 "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    assert float(record["case"]["solver"]["cpdi_max_aspect"]) == float(bound)   # JSON: "inf"
    assert record["case"]["column"]["geometry"] == geometry
    assert main(["run", "--shape", "quadratic", "--cpdi-max-aspect", bound,
                 "--out", str(tmp_path / "other")]) == 2


@pytest.mark.parametrize("geometry", ["plane", "axisym"])
@pytest.mark.parametrize("F_diag", [(1.0, 1.0), (2.0, 0.5)])
def test_corner_exactly_on_a_node_line(geometry, F_diag):
    """A grid whose numbers are exact in binary (h = 1/4 m, origin -1/2 m, l = 1/16 m): a
    domain x_p + diag(a, b) [-l, l]^2 with x_p = (1 + a l, 1 + b l) has its lower-left
    corner exactly on the node lines x = 1, y = 1 (grid coordinate 6). That corner takes node
    6 as its first, with hat weights exactly (1, 0); moved one ulp down (x_p - ulp) it takes
    node 5 at weight ~4e-16 and node 6 at 1 - 4e-16. The node weights summed over the corners
    then change by the move only (4e-15: one ulp of x_p is 9e-16 in grid units, times the
    weights' slopes; measured 1.3e-15), as the hat is continuous across the line; the
    partition of unity holds (1e-15) and the C shares equal the twin's. The support box and
    the grid check compute the corners with the same arithmetic (shape.h cpdi_frame), so the
    first node they use is this one."""
    h, lp = 0.25, 0.0625
    grid = make_grid("cpdi", geometry, h, 4.0, 4.0, half_width=lp, cpdi_max_aspect=math.inf)
    assert grid.ox == -0.5 and grid.oy == -0.5
    s = {**grid.settings(), "transfer": _core.TRANSFER_FLIP}
    a, b = F_diag
    x0 = np.array([1.0 + a * lp, 1.0 + b * lp])
    xs = np.array([x0, np.nextafter(x0, 0.0), np.nextafter(x0, 4.0)])
    F = np.tile([a, 0.0, 0.0, b, 1.0], (3, 1))
    node, w, dw = _core.cpdi_weights(xs, F, s)
    rnode, rw, rdw = ref.cpdi_weights(xs, F, s)
    first = (6 + 6 * grid.nx, 5 + 5 * grid.nx, 6 + 6 * grid.nx)   # corner 0's first node
    for i in range(3):
        assert node[i, 0] == first[i], i
        assert np.array_equal(node[i], rnode[i])
    assert abs(w[0, 0] - 0.25 * (1.0 if geometry == "plane" else 1 - a * lp / (3 * x0[0]))) < 1e-16
    assert w[0, 1] == 0.0 and w[0, 2] == 0.0 and w[0, 3] == 0.0
    assert 0 < w[1, 0] < 1e-15
    assert_allclose(w, rw, rtol=0, atol=1e-15)
    assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    sums = [{} for _ in range(3)]
    for i in range(3):
        for k in range(16):
            sums[i][node[i, k]] = sums[i].get(node[i, k], 0.0) + w[i, k]
    for i in (1, 2):
        for k in set(sums[0]) | set(sums[i]):
            assert abs(sums[i].get(k, 0.0) - sums[0].get(k, 0.0)) < 4e-15, (i, k)
