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
