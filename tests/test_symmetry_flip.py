"""The symmetry plane / axis and the FLIP update (mpm/src/grid.c, 6.).

A cloud with no stress and no gravity moves ballistically: every particle keeps its velocity.
With a symmetry plane at x = 0 (the axis r = 0 in r-z) the cloud's mirror image moves with
-v_x, so the node column on the plane carries zero normal momentum, before the update as
after it, and its FLIP increment is zero. Before session 11 the plane's node took its
v_old from the real particles alone (the fold adds the images to the nodes off the plane
only), and the wall then took the first particle column's normal velocity out at every step:
a cloud stretching away from the wall, v_x = c x, had its first column reversed in one step
(v_x 0.25 c h -> -0.02 c h at the quadratic spline). That left the strip standing at the
symmetry wall in the tall plane collapses (docs/known-limits.md).
"""
import numpy as np
import pytest

from helpers import simulation
from mpm import block
from mpm.config import Material

H = 0.01
RATE = 1.0        # 1/s: v_x = RATE x


def _stretching_cloud(shape, geometry, transfer="flip"):
    """A block 0 <= x <= 6 h, 5 h <= y <= 9 h at 2 x 2 per cell, v = (RATE x, 0), on a
    material that builds no stress in these 20 steps (E = 1e-6 Pa), without gravity."""
    mat = Material(model="elastic", youngs_modulus=1e-6, poisson_ratio=0.3, density=1500.0)
    p = block(0.0, 5 * H, 6 * H, 4 * H, H / 2, 1500.0, geometry=geometry)
    p.v[:, 0] = RATE * p.x[:, 0]
    p.v[:, 1] = 0.0
    sim = simulation(p, shape=shape, geometry=geometry, material=mat, h=H, length=0.2,
                     height=0.2, dt=1e-4, gravity=0.0, transfer=transfer,
                     half_width=H / 4 if shape == "gimp" else None,
                     **({"flip": 1.0} if transfer == "flip" else {}))
    return sim, p


@pytest.mark.parametrize("geometry", ["plane", "axisym"])
@pytest.mark.parametrize("shape", ["linear", "quadratic", "gimp"])
def test_a_stress_free_cloud_keeps_its_velocity_at_the_symmetry_wall(shape, geometry):
    """Pure FLIP, 20 steps: every particle's velocity unchanged to 1e-9 of the largest speed
    (the stress the 1e-6 Pa modulus builds is ~1e-10 of the momentum flux; round-off
    ~1e-15), the first particle column (x = h / 4) included. Before the fix its v_x changed
    by 100 % of its value in the first step."""
    sim, p = _stretching_cloud(shape, geometry)
    v0 = p.v.copy()
    sim.advance(20)
    scale = np.abs(v0).max()
    first = p.x[:, 0] < H / 2 + 1e-3 * H       # x0 = h / 4, moved by ~RATE h / 4 * 20 dt
    assert first.sum() == 8
    err = np.abs(p.v - v0).max()
    assert err < 1e-9 * scale, (err, scale)
    assert np.abs(p.v[first, 0] - v0[first, 0]).max() < 1e-9 * scale
