"""The grain-scale front (comparisons/profiles.py grain_front) against closed forms.

A block of particles, a film thinner than half a grain beyond it, a uniform r-z layer, and a
particle whose link to the main mass flickers: the front reads where the deposit averaged
over one grain is half a grain thick, whatever the particle spacing.
"""
import numpy as np
import pytest

from comparisons import profiles as P

D = 0.005                # the grain
S = D / 8                # an MPM spacing finer than the grain


def block(L, H, s, x0=0.0):
    nx, ny = int(round((L - x0) / s)), int(round(H / s))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    return np.column_stack((x0 + (i.ravel() + 0.5) * s, (j.ravel() + 0.5) * s))


def plane_front(p_x, s=S, d=D, **kw):
    return P.grain_front(p_x, np.full(len(p_x), s * s), s, d, **kw)


@pytest.mark.parametrize("H", [2 * D, 5 * D, 20 * D])
def test_block_front_is_where_the_window_holds_half_a_grain(H):
    """Closed form for a block [0, L] x [0, H]: a window centred at c holds H (L - c + l/2) / l
    of bulk thickness, >= l/2 while c <= L + l/2 - l^2 / (2 H); the front is c + l/2. The
    points sit at the centres of their squares and the centres step by l / 16, so the read
    front lies within l / 16 + s of it."""
    L = 0.1
    expected = L + D - D * D / (2 * H)
    assert abs(plane_front(block(L, H, S)) - expected) <= D / 16 + S


def test_a_film_thinner_than_half_a_grain_does_not_count():
    """A block 10 d thick, then a film of three rows (3/8 d) for 0.1 m: the connected front
    follows the film to its end, the grain front stays at the block's (closed form above)."""
    L, H = 0.1, 10 * D
    film = block(0.2, 3 * S, S, x0=L)
    p_x = np.vstack((block(L, H, S), film))
    assert P.connected_front(p_x, S) == pytest.approx(0.2, abs=1e-12)
    assert abs(plane_front(p_x) - (L + D - D * D / (2 * H))) <= D / 16 + S
    thick = np.vstack((block(L, H, S), block(0.2, 5 * S, S, x0=L)))   # 5/8 d: it counts
    assert abs(plane_front(thick) - (0.2 + D - D * D / (2 * 5 * S))) <= D / 16 + S


def test_the_front_does_not_depend_on_the_spacing():
    """The same block at spacings d / 2, d / 4 and d / 16 reads the same front within the
    discretisation bound (l / 16 + s)."""
    L, H = 0.1, 4 * D
    expected = L + D - D * D / (2 * H)
    for s in (D / 2, D / 4, D / 16):
        assert abs(plane_front(block(L, H, s), s=s) - expected) <= D / 16 + s


def test_a_coarse_cloud_uses_its_own_spacing():
    """Spacing larger than the grain: the window is the spacing (l = max(d, s))."""
    s = 2 * D
    L, H = 0.1, 5 * s
    expected = L + s - s * s / (2 * H)
    assert abs(plane_front(block(L, H, s), s=s) - expected) <= s / 16 + s


def test_a_flickering_link_moves_the_connected_front_not_the_grain_front():
    """A small patch of particles 1.4 or 1.6 spacings beyond a block: the connected front jumps
    by the patch (it is linked, then not), the grain front does not move (the patch is
    thinner than half a grain)."""
    L, H = 0.1, 4 * D
    base = block(L, H, S)
    fronts = {}
    for gap in (1.4, 1.6):
        patch = np.array([[L - S / 2 + gap * S + k * S, S / 2] for k in range(6)])
        p_x = np.vstack((base, patch))
        fronts[gap] = (P.connected_front(p_x, S), plane_front(p_x))
    assert fronts[1.4][0] - fronts[1.6][0] > 6 * S - 1e-12
    assert fronts[1.4][1] == fronts[1.6][1]


def test_rz_uniform_layer_reads_its_thickness():
    """A uniform r-z layer of thickness t over [0, R], volumes per radian r s^2: a window
    inside the layer holds exactly t (its footprint is (b^2 - a^2) / 2 per radian), so a layer
    0.4 d thick is nowhere half a grain thick (the front is that of its points), and one
    0.6 d thick ends as the plane block does, at R + l - l^2 / (2 t) for R >> l."""
    R = 0.1
    for t, covered in ((0.6 * D, True), (0.4 * D, False)):
        p_x = block(R, t, S)
        vol = p_x[:, 0] * S * S
        front = P.grain_front(p_x, vol, S, D, geometry="axisym")
        if covered:
            # the last window [a, R] holds t (R^2 - a^2) / 2 over c l: t (R - a) / l to
            # O(l / R), >= l / 2 while R - a >= l^2 / (2 t)
            expected = R + D - D * D / (2 * t)
            assert abs(front - expected) <= D / 16 + S
        else:
            assert front == pytest.approx(p_x[:, 0].max() + S / 2)
    plane = P.grain_front(block(R, 0.6 * D, S), np.full(len(block(R, 0.6 * D, S)), S * S), S, D)
    assert abs(plane - (R + D - D * D / (1.2 * D))) <= D / 16 + S


def test_refusals():
    p_x = block(0.01, 0.01, S)
    vol = np.full(len(p_x), S * S)
    with pytest.raises(ValueError, match="volume"):
        P.grain_front(p_x, vol[:-1], S, D)
    with pytest.raises(ValueError, match="volume"):
        P.grain_front(p_x, np.zeros(len(p_x)), S, D)
    with pytest.raises(ValueError, match="grain"):
        P.grain_front(p_x, vol, S, 0.0)
    with pytest.raises(ValueError, match="geometry"):
        P.grain_front(p_x, vol, S, D, geometry="3d")
    with pytest.raises(ValueError, match="volume and grain"):
        P.extract(p_x, S, volume=vol)


def test_height_at_wall_on_grain_bins_reads_past_a_strip_one_spacing_wide():
    """A flat block 6 d high with a strip two spacings wide at the wall standing 2 d higher
    (what the plane a = 2.7 MPM deposit holds at 64 cells, 1-3 spacings wide): bins of one
    spacing (the median of three) read the strip; bins of one grain, the harness's, read the
    block."""
    L, H = 0.1, 6 * D
    strip = block(2 * S, H + 2 * D, S)
    p_x = np.vstack((strip, block(L, H, S, x0=2 * S)))
    assert P.height_at_wall(p_x, S) == pytest.approx(H + 2 * D, abs=1e-12)
    assert P.height_at_wall(p_x, S, bin_width=D) == pytest.approx(H, abs=1e-12)
    vol = np.full(len(p_x), S * S)
    assert P.extract(p_x, S, volume=vol, grain=D).H_inf == pytest.approx(H, abs=1e-12)
    assert P.extract(p_x, S).H_inf == P.height_at_wall(p_x, S)
    with pytest.raises(ValueError, match="bin_width"):
        P.height_at_wall(p_x, S, bin_width=0.0)
