"""CPDI1 in r-z (mpm/src/shape.h, "Axisymmetric CPDI"): the weights are the r-weighted
averages of the corner interpolant over the domain's ring, the hoop terms take its plain
average. Against closed forms and the numpy twin (mpm/_reference.py, written from Gauss
points over the domain, not from shape.h's edge sums), next to the axis (domains with corners
at r < 0, folded by the grid's mirror) and away from it; a uniform radial expansion; discrete
equilibrium of a uniform stress; the geostatic cylinder; conservation.
"""
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import cpdi_twin_errors
from mpm import Particles, Simulation, _core, block, case_from_dict, make_grid
from mpm import _reference as ref
from mpm.config import CPDI_MAX_ASPECT, Material
from mpm.run import prepare, run_case

G = 9.81
H = 0.01          # cell size [m]
LP = H / 4        # half-width of the undeformed domain: 2 x 2 particles per cell
PAD = 2           # ghost cells behind the axis (mpm/grid.py)


def _grid(aspect=CPDI_MAX_ASPECT, geometry="axisym"):
    return make_grid("cpdi", geometry, H, 0.3, 0.2, half_width=LP, cpdi_max_aspect=aspect)


def _settings(grid):
    return {**grid.settings(), "transfer": _core.TRANSFER_FLIP}


def _random_F(rng, n, spread, min_det=0.2):
    A = np.eye(2) + spread * rng.normal(size=(n, 2, 2))
    A[np.linalg.det(A) < 0, :, 0] *= -1
    A[np.linalg.det(A) < min_det] = np.eye(2)
    F = np.ones((n, 5))
    F[:, :4] = A.reshape(-1, 4)
    return F


def _node_xy(grid, node):
    return np.stack([grid.ox + (node % grid.nx) * grid.h, grid.oy + (node // grid.nx) * grid.h],
                    axis=-1)


def _cloud(rng, n, r_lo, r_hi, spread):
    """n particles at radii in [r_lo, r_hi], heights 0.05-0.15 m, random F (the corners of
    those nearest the axis reach r < 0 when r_lo < the domain's half-extent)."""
    x = np.column_stack([r_lo + (r_hi - r_lo) * rng.random(n), 0.05 + 0.1 * rng.random(n)])
    return x, _random_F(rng, n, spread)


def _corner_moments(x, F, aspect):
    """The closed forms of the ring averages of the parallelogram x_p + Fd [-l, l]^2
    (r1 = Fd (l, 0), r2 = Fd (0, l); xi, eta uniform on [-1, 1], variance 1/3):
    (1 / A r_p) int r^2 dA = r_p + (r1x^2 + r2x^2) / 3 r_p and
    (1 / A r_p) int z r dA = z_p + (r1x r1y + r2x r2y) / 3 r_p."""
    Fd = ref.cpdi_domain_F(F[:, :4].reshape(-1, 2, 2), aspect)
    r1, r2 = LP * Fd[:, :, 0], LP * Fd[:, :, 1]
    rr = x[:, 0] + (r1[:, 0] ** 2 + r2[:, 0] ** 2) / (3 * x[:, 0])
    zr = x[:, 1] + (r1[:, 0] * r1[:, 1] + r2[:, 0] * r2[:, 1]) / (3 * x[:, 0])
    return np.column_stack([rr, zr])


@pytest.mark.parametrize("where", ["axis", "away"])
@pytest.mark.parametrize("aspect", [math.inf, CPDI_MAX_ASPECT])
def test_weights_partition_unity_closed_forms_and_twin(where, aspect):
    """1000 particles at random F (I + 0.5 N, det F >= 0.2), unbounded or at the default
    aspect bound, next to the axis (r_p in [0.3 l, 1.5 h]: 19-20 % of the domains have a
    corner at r < 0, on the ghost nodes) or away from it (r_p in [8 h, 20 h]). Tolerances
    are 3-5 times the largest error measured over the four cases: sum_I S_Ip = 1 (1e-15;
    2.2e-16), sum_I grad S_Ip = 0 (1e-15 of sum |grad S|; 2.5e-16), the r-weighted centroid
    sum_I S_Ip x_I against the ring moments' closed form (5e-16 m; 8.3e-17),
    sum_I x_I (x) grad S_Ip = I (exact for the interpolant of a linear field: 3e-13; 7.1e-14,
    grid coordinates ~ 30 times the sums' round-off), and the C shares equal the numpy
    twin's Gauss-point integrals (weights 5e-15, 1.7e-15; gradients 2e-14 of the largest,
    5.7e-15)."""
    rng = np.random.default_rng(7)
    grid = _grid(aspect)
    s = _settings(grid)
    x, F = _cloud(rng, 1000, *((0.3 * LP, 1.5 * H) if where == "axis" else (8 * H, 20 * H)), 0.5)
    node, w, dw = _core.cpdi_weights(x, F, s)
    rnode, rw, rdw = ref.cpdi_weights(x, F, s)
    assert np.array_equal(node, rnode)
    assert np.abs(w - rw).max() < 5e-15
    assert np.abs(dw - rdw).max() < 2e-14 * np.abs(dw).max()
    assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    assert np.abs(dw.sum(axis=1)).max() < 1e-15 * np.abs(dw).sum(axis=1).max()
    X = _node_xy(grid, node)
    assert_allclose(np.einsum("pk,pkd->pd", w, X), _corner_moments(x, F, aspect), rtol=0, atol=5e-16)
    assert_allclose(np.einsum("pka,pkb->pab", X, dw), np.broadcast_to(np.eye(2), (1000, 2, 2)),
                    rtol=0, atol=3e-13)
    behind = (ref.cpdi_corners(x, F, s)[0][..., 0] < 0).any(axis=1)
    print(f"{where}: {behind.mean():.1%} of the domains have a corner at r < 0")
    assert behind.mean() > (0.15 if where == "axis" else -1)
    # the plane weights of the same domains: the plain averages 1/4 sum_c N_I(x_c), which the
    # hoop terms take, and which the r-weighted ones equal only where r is constant
    _, wp, _ = _core.cpdi_weights(x, F, _settings(_grid(aspect, "plane")))
    assert_allclose(wp.sum(axis=1), 1.0, rtol=0, atol=2e-15)
    assert_allclose(np.einsum("pk,pk->p", wp, X[..., 0]), x[:, 0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("rp", [LP, 1.5 * LP, 0.0525, 0.1537])
def test_square_domain_closed_form(rp):
    """F = I: the square of half-width l at (r_p, z_p), worked by hand from the ring
    averages with r = r_p + l xi, Q_c = (1 + sx xi)(1 + sy eta) / 4: corner c's factor
    wc = 1/4 + sx l / 12 r_p and its gradient vector (sx / 4 l, sy / 4 l + sx sy / 12 r_p)
    (the z part carries the r-weighting, the r part not); at r_p = l the inner corners lie
    on the axis. The C shares are these times the corner's hat values N_I(x_c) (read as 4
    times the plane shares), to 1e-15 (weights) and 1e-12 1/m (gradients ~ 100 1/m)."""
    x = np.array([[rp, 0.1025]])
    F = np.array([[1.0, 0.0, 0.0, 1.0, 1.0]])
    _, w, dw = _core.cpdi_weights(x, F, _settings(_grid()))
    _, wp, _ = _core.cpdi_weights(x, F, _settings(_grid(geometry="plane")))
    for c, (sx, sy) in enumerate(ref.CPDI_SIGNS):
        hat = 4 * wp[0, 4 * c:4 * c + 4]
        wc = 0.25 + sx * LP / (12 * rp)
        g = np.array([sx / (4 * LP), sy / (4 * LP) + sx * sy / (12 * rp)])
        assert_allclose(w[0, 4 * c:4 * c + 4], wc * hat, rtol=0, atol=1e-15)
        assert_allclose(dw[0, 4 * c:4 * c + 4], hat[:, None] * g, rtol=0, atol=1e-12)


# ---- the kernels: against the twin, a uniform expansion, a uniform stress ------------------

def _sim(p, **kw):
    material = kw.pop("material", None) or Material()
    return Simulation(_grid(), p, material, dt=0.4 * H / material.p_wave_speed, **kw)


def _axis_cloud(seed=23, n=600, spread=0.3):
    """n particles at r in [0.3 l, 0.1 m], z in [0.05, 0.15] m (every 6th at r < 1.5 h,
    most of those with a corner at r < 0), random F, velocities and stresses; volume and
    mass per radian (vol0 = 4 l^2 det F r_p, the domain's ring)."""
    rng = np.random.default_rng(seed)
    r = np.where(np.arange(n) % 6 == 0, 0.3 * LP + 1.5 * H * rng.random(n), 0.1 * rng.random(n) + 0.3 * LP)
    x = np.column_stack([r, 0.05 + 0.1 * rng.random(n)])
    F = _random_F(rng, n, spread)
    J = np.linalg.det(F[:, :4].reshape(-1, 2, 2))
    vol0 = 4 * LP ** 2 * x[:, 0]
    return Particles(x=x, v=rng.normal(scale=0.1, size=(n, 2)), stress=rng.normal(scale=1e3, size=(n, 4)),
                     mass=1500 * vol0, vol0=vol0, J=J, F=F)


def test_p2g_and_g2p_match_twin_in_rz():
    """r-z CPDI P2G (600 particles, a sixth next to the axis) equals the twin's node-by-node
    sums (2e-14 of the largest nodal value; measured 5.2e-15), with the mass (1e-14; 0) and
    the axial momentum (1e-15 of sum |m v_z|; 2.7e-17) kept; after a grid update, G2P
    (mu(I)) gives the twin's x (1e-17 m; 8.7e-19), v (1e-15 of the largest; 7.6e-17), J and
    F (2e-15; 4.4e-16) and stress (5e-14 of its scale; 1.1e-14)."""
    from mpm.materials import MATERIALS
    s = _sim(_axis_cloud())
    p = s.particles
    _core.p2g(p.as_tuple(), s.g_node, s.g_work, s.settings)
    want = ref.cpdi_p2g(p.as_tuple(), s.settings)
    assert np.abs(s.g_node - want).max() < 2e-14 * np.abs(want).max()
    assert_allclose(s.g_node[:, 0].sum(), p.mass.sum(), rtol=1e-14)
    assert_allclose(s.g_node[:, 2].sum(), (p.mass * p.v[:, 1]).sum(), rtol=0,
                    atol=1e-15 * np.abs(p.mass * p.v[:, 1]).sum())
    s.settings["model"] = MATERIALS["mu_i"]
    _core.grid_update(s.g_node, s.settings, 0.0)
    before = tuple(a.copy() for a in p.as_tuple())
    x, v, stress, J, F = ref.cpdi_g2p(before, s.g_node, s.settings)
    status, _ = _core.g2p(p.as_tuple(), s.g_node, s.settings)
    assert status == _core.STATUS_OK
    assert_allclose(p.x, x, rtol=0, atol=1e-17)
    assert np.abs(p.v - v).max() < 1e-15 * np.abs(v).max()
    assert_allclose(p.J, J, rtol=2e-15)
    assert_allclose(p.F, F, rtol=0, atol=2e-15)
    assert np.abs(p.stress - stress).max() <= 5e-14 * np.abs(stress).max()


def test_uniform_radial_expansion_has_divergence_2c():
    """The grid field v_r = c r, v_z = 0 on every node (the ghosts behind the axis included:
    their mirrored velocity -c |r| is the same line), gathered by 600 particles at random F
    (a sixth with corners at r < 0): L_rr = c, L_rz = L_zr = L_zz = 0 (the r-weighted
    gradient of a linear field is exact) and the hoop rate v_r / r_p = c (the plain average
    reproduces r), so div v = L_rr + L_zz + v_r / r = 2 c at each particle. Read back from
    the tracked F after one G2P (F_new = (I + dt L) F, F_tt *= 1 + dt v_r / r) with dt c =
    1e-2: L to 2e-13 c (measured 4.5e-14: F's round-off over dt c), the hoop rate to 5e-15
    (8.9e-16), div v to 2e-13 (5.4e-14)."""
    s = _sim(_axis_cloud(n=600))
    p = s.particles
    c = 1e-2 / s.dt
    nodes = _node_xy(s.grid, np.arange(s.grid.n_nodes))
    s.g_node.reshape(-1, 5)[:] = 0.0
    s.g_node.reshape(-1, 5)[:, 1] = c * nodes[:, 0]
    F0 = p.F.copy()
    status, _ = _core.g2p(p.as_tuple(), s.g_node, s.settings)
    assert status == _core.STATUS_OK
    F0m, F1m = F0[:, :4].reshape(-1, 2, 2), p.F[:, :4].reshape(-1, 2, 2)
    L = (F1m @ np.linalg.inv(F0m) - np.eye(2)) / s.dt
    hoop = (p.F[:, 4] / F0[:, 4] - 1) / s.dt
    assert_allclose(L / c, np.broadcast_to([[1.0, 0.0], [0.0, 0.0]], L.shape), rtol=0, atol=2e-13)
    assert_allclose(hoop / c, 1.0, rtol=0, atol=5e-15)
    assert_allclose((L[:, 0, 0] + L[:, 1, 1] + hoop) / c, 2.0, rtol=0, atol=2e-13)


@pytest.mark.parametrize("deform", [False, True])
def test_uniform_stress_is_balanced_next_to_the_axis(deform):
    """sigma_rr = sigma_tt = sigma_zz = -p on a 2 x 2 per cell lattice filling [0, R] x
    [0, H] (the inner domains' corners exactly on the axis), undeformed or mapped by
    F = [[1.2, 0], [0.25, 0.8]] (positions and domains together: the domains still tile,
    now as sheared parallelograms straddling node lines): the radial force (gradient plus
    hoop part, node r = h with its ghost folded in) on the nodes r = h, 2 h, 3 h, away from
    the rim and the ends, vanishes to 2e-14 of the gradient part (round-off; measured 4.8e-15
    and 2.1e-15): the weights are exact ring integrals of the corner interpolant, which is
    continuous across the edges the domains share."""
    R, Z, dp = 0.1, 0.1, H / 2
    p = block(0.0, 0.0, R, Z, dp, 1500.0, geometry="axisym")
    if deform:
        Fm = np.array([[1.2, 0.0], [0.25, 0.8]])
        p.x[:] = p.x @ Fm.T
        p.F[:, :4] = Fm.ravel()
        p.vol0[:] = dp * dp * np.linalg.det(Fm) * p.x[:, 0]
        p.mass[:] = 1500 * p.vol0
    p.stress[:] = -1000.0 * np.array([1.0, 1.0, 0.0, 1.0])
    sim = _sim(p, gravity=0.0)

    def radial_force():
        _core.p2g(p.as_tuple(), sim.g_node, sim.g_work, sim.settings)
        nodes = sim.g_node.reshape(sim.grid.ny, sim.grid.nx, 5)
        rows = slice(PAD + 3, PAD + 7)                    # node rows z = 3 h .. 6 h
        fold = nodes[rows, PAD + 1, 3] - nodes[rows, PAD - 1, 3]   # r = h and its ghost at -h
        return np.column_stack([fold, nodes[rows, PAD + 2, 3], nodes[rows, PAD + 3, 3]])

    f_r = radial_force()
    p.stress[:, 3] = 0.0
    scale = np.abs(radial_force()).max()
    print(f"cpdi deform={deform}: residual / gradient part at r = h, 2h, 3h: "
          f"{np.abs(f_r).max(axis=0) / scale}")
    assert np.abs(f_r).max() < 2e-14 * scale


# ---- the solver: conservation, the geostatic cylinder --------------------------------------

def test_mass_and_axial_momentum_to_round_off():
    """The random r-z cloud (a sixth next to the axis, its domains reaching the ghost nodes
    the axis folds), mu(I), no gravity, no other wall in reach: 50 steps keep the mass
    exactly (per particle) and the axial momentum to 1e-15 of sum m |v| (the internal
    forces' z parts sum to zero, the fold keeps them; measured 8.6e-18). The radial
    momentum is not conserved in r-z (the hoop force)."""
    p = _axis_cloud(seed=5, n=400)
    p.stress[:] = 0.0
    sim = _sim(p, gravity=0.0, gate_x=math.inf, base="free-slip")
    mass0 = p.mass.copy()
    scale = np.abs(p.mass[:, None] * p.v).sum()
    mz0 = (p.mass * p.v[:, 1]).sum()
    sim.advance(50)
    assert np.abs(p.stress).max() > 0.0                        # it deformed
    err = abs((p.mass * p.v[:, 1]).sum() - mz0) / scale
    print(f"axial momentum change / sum m|v|: {err:.1e}")
    assert err < 1e-15
    assert np.array_equal(p.mass, mass0)
    assert np.all(np.isfinite(p.F))


def _closed_cylinder(**solver):
    return case_from_dict({
        "column": {"geometry": "axisym", "aspect": 0.7, "width": 0.2},
        "domain": {"cells_per_width": 20},
        "gate": {"mode": "closed"},
        "solver": {"shape": "cpdi", "t_end": 0.06, "damping": 400.0, "settle": False,
                   "stop_at_rest": False, **solver},
        "output": {"snapshots": 0},
    })


def _cell_means(y, values, h):
    cells = np.floor(y / h).astype(int)
    return np.array([values[cells == k].mean() for k in np.unique(cells)])


def test_geostatic_cylinder_with_gate_closed(tmp_path):
    """tests/test_gimp.py's r-z geostatic column with CPDI: gate closed (a cylindrical wall
    at r0), zero initial stress, settled with grid damping: sigma_zz = -rho g (H - z) per
    cell row from two cells below the top to the base to 8e-3 (uGIMP's bound there), and
    to 5e-4, a small multiple of CPDI's own error (measured 1.35e-4, next to the axis
    too), sigma_rr K0 times it (1e-2), the cells next to the axis (r < 2 h) the same;
    nothing past the wall."""
    case = _closed_cylinder()
    metrics = run_case(case, tmp_path / "run", progress=False)
    final = np.load(tmp_path / "run" / "final.npz")
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["resolved"]["extensive_per"] == "radian"
    x, s = final["x"], final["stress"]
    H0, rho, h = metrics["H0"], case.material.density, 0.01
    keep = H0 - x[:, 1] > 2 * h
    got = _cell_means(x[keep, 1], s[keep, 1], h)
    want = _cell_means(x[keep, 1], -rho * G * (H0 - x[keep, 1]), h)
    axis = keep & (x[:, 0] < 2 * h)
    got_axis = _cell_means(x[axis, 1], s[axis, 1], h)
    want_axis = _cell_means(x[axis, 1], -rho * G * (H0 - x[axis, 1]), h)
    print(f"cpdi r-z geostatic: max relative error {np.max(np.abs(got / want - 1)):.2e}, "
          f"next to the axis {np.max(np.abs(got_axis / want_axis - 1)):.2e}")
    assert len(got) >= 9
    assert_allclose(got, want, rtol=8e-3)
    nu = case.material.poisson_ratio
    assert_allclose(_cell_means(x[keep, 1], s[keep, 0], h), nu / (1 - nu) * got, rtol=1e-2)
    assert_allclose(got_axis, want_axis, rtol=8e-3)
    assert_allclose(got, want, rtol=5e-4)
    assert_allclose(got_axis, want_axis, rtol=5e-4)
    assert x[:, 0].max() <= metrics["L0"] + 0.5 * h


def test_geostatic_initial_stress_in_balance():
    """tests/test_axisym.py's started-geostatic cylinder with CPDI (sigma_rr = sigma_tt =
    K0 sigma_zz, no damping): after 0.02 s max |v| < 0.005 m/s and sigma_zz kept to 1 %
    off the axis and in the cell column next to it (that test's standard). CPDI on the
    2 x 2 lattice integrates the linear hats exactly over each ring, so the start is in
    discrete equilibrium to round-off, as the linear spline's (0 there): measured
    max |v| 3.1e-17 m/s and sigma_zz moved 1.2e-14, asserted < 1e-15 m/s and 1e-13."""
    prepared = prepare(_closed_cylinder(initial_stress="geostatic", damping=0.0))
    sim, h = prepared.simulation, 0.01
    p = sim.particles
    s0 = p.stress.copy()
    sim.advance(sim.steps_until(0.02))
    keep = prepared.H0 - p.x[:, 1] > 2 * h
    off_axis = keep & (p.x[:, 0] > h)
    rel = np.abs(p.stress[keep, 1] / s0[keep, 1] - 1)
    print(f"cpdi r-z started geostatic: max |v| {np.abs(p.v).max():.2e} m/s, sigma_zz moved "
          f"{rel.max():.2e} (off axis {np.abs(p.stress[off_axis, 1] / s0[off_axis, 1] - 1).max():.2e})")
    assert np.abs(p.v).max() < 0.005
    assert_allclose(p.stress[off_axis, 1], s0[off_axis, 1], rtol=0.01)
    assert_allclose(p.stress[keep & ~off_axis, 1], s0[keep & ~off_axis, 1], rtol=0.01)
    assert np.abs(p.v).max() < 1e-15
    assert rel.max() < 1e-13


@pytest.mark.parametrize("order", ["usl", "musl", "usf"])
def test_step_loop_equals_its_numpy_twin_in_rz(order):
    """Eight r-z CPDI steps of the C loop (mu(I), Coulomb base, the random cloud with a
    sixth next to the axis; sorted every 3 steps on two threads) against eight steps of the
    twin cpdi_step (the r-z hoop terms and weights, USL's modified update, MUSL's and USF's
    phases): the same to 2e-14 of each field's largest value (measured 1.4e-15 / 1.8e-15 /
    2.2e-15 for USL / MUSL / USF: the nodal sums added in another order)."""
    def sim(**kw):
        p = _axis_cloud(seed=31, n=400)
        p.x[:, 1] -= 0.045                                  # the lowest within reach of the base
        return _sim(p, base="coulomb", base_friction=0.4, **kw)

    errors = cpdi_twin_errors(sim(threads=2, sort_every=3), sim(), order)
    worst = max(errors.values())
    for field, err in errors.items():
        assert err <= 2e-14, field
    print(f"{order}: largest relative difference {worst:.1e}")
