"""One extraction for every particle cloud: front, surface profile h(x), final height H_inf.

MPM particles and DEM grains go through the same functions, so that a difference between
the engines is never a difference between two definitions (``docs/references.md``: the front
definition alone changes a DEM answer by 30-60 %).

Arrays: ``p_x`` is ``(N, 2)`` float64, column 0 the runout coordinate (x, or r for an
axisymmetric run) with the back wall / axis at x = 0, column 1 the height z (up). A 3D DEM
cloud ``(N, 3)`` is first projected with :func:`project_cloud`. ``spacing`` is the particle
size d: the MPM particle spacing (cell size / particles per direction) or the grain diameter.

Conventions (every function below uses them)
--------------------------------------------
Particle size
    A particle stands for a square of side d centred on it. A front is therefore the x of
    the farthest particle *plus d / 2*, and a surface height the z of the highest particle
    *plus d / 2*: a rectangle of particles at ((i + 0.5) d, (j + 0.5) d) filling
    [0, L] x [0, H] reads front L and height H.
Particle domain (a cloud that carries its deformation gradient, ``p_F``)
    An MPM particle's square is its initial one, of side d, carried by the motion: the
    parallelogram x_p + F [-d/2, d/2]^2 (F the in-plane 2 x 2 part, ``p_F[:, :4]`` =
    xx, xy, yx, yy). The surface is then the upper envelope of these parallelograms (the
    highest top over the particles whose domain spans x); with F = I it is the square rule
    above. The front stays the square rule's (farthest point + d / 2): the domains' reach,
    x_p + (|F_xx| + |F_xy|) d / 2, is not a measure of where material is once a thin layer is
    stretched and its points separate (pure FLIP, the seed preset: F_xx up to 67 at the tip of
    the a = 0.7 column on a no-slip base, which put the domain front at 2.21 L0 where the
    points end at 1.27 L0). Clouds without F (DEM grains) keep the square of side d, and so
    does a particle whose domain is not a continuum's (:func:`continuum_domains`: det F <= 0,
    or a domain reaching more than ``link`` spacings above or below its point, as a separated
    pure-FLIP particle's does).
Main mass
    Two particles are neighbours when their distance is <= ``link * spacing`` (default 1.5:
    the 8 neighbours of a square lattice). The main mass is the largest connected component,
    by particle count, or by mass when ``mass`` is given (ties: the first component found).
    The connected front, the profile and H_inf use the main mass only; the percentile front
    uses every particle. Connectivity is judged in the projected (x, z) plane.
Stop time
    The first output time after which the front stays within a tolerance of its final value;
    see :func:`front_stop`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mpm import cloud_components

__all__ = [
    "project_cloud",
    "project_velocity",
    "main_mass",
    "connected_front",
    "percentile_front",
    "grain_window",
    "grain_front",
    "surface_profile",
    "height_at_wall",
    "front_and_wall_height",
    "continuum_domains",
    "StopTime",
    "front_stop",
    "stop_time",
    "Extraction",
    "extract",
]

GEOMETRIES = ("plane", "axisym")
WALL_BINS = 3          # bins next to the wall whose median is H_inf (height_at_wall)
DEFAULT_LINK = 1.5
DEFAULT_PERCENTILE = 99.0
#: Relative slack on "a particle covers a grid point" (|x_k - x_p| <= d / 2), for round-off.
_COVER_SLACK = 1e-9


# ---------------------------------------------------------------------------------------
# Input validation
# ---------------------------------------------------------------------------------------


def _as_cloud(p_x, name="p_x", ncols=(2,)):
    """Return ``p_x`` as a finite float64 ``(N, k)`` array with ``k in ncols``, N >= 1."""
    try:
        arr = np.asarray(p_x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array of shape (N, 2)") from None
    cols = " or ".join(str(c) for c in ncols)
    if arr.ndim != 2 or arr.shape[1] not in ncols:
        raise ValueError(f"{name} must have shape (N, {cols}), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one particle")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


def _as_positive(value, name, *, allow_zero=False):
    """Return ``value`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return v


def _as_mass(mass, n):
    """Return per-particle weights ``(n,)``: ones when ``mass`` is None."""
    if mass is None:
        return np.ones(n)
    m = np.asarray(mass, dtype=np.float64)
    if m.shape != (n,):
        raise ValueError(f"mass must have shape ({n},) like p_x, got {m.shape}")
    if not np.all(np.isfinite(m)) or np.any(m < 0.0):
        raise ValueError("mass must be finite and >= 0")
    if m.sum() <= 0.0:
        raise ValueError("mass must not be all zero")
    return m


def _as_deformation(p_F, n):
    """``p_F`` as a finite ``(n, 4)`` array (xx, xy, yx, yy), or None. An ``(n, 5)`` array
    (the MPM's, with the hoop / out-of-plane stretch last) gives its first four columns;
    ``(n, 2, 2)`` is taken row-major."""
    if p_F is None:
        return None
    try:
        F = np.asarray(p_F, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("p_F must be a numeric array of shape (N, 4), (N, 5) or (N, 2, 2)") from None
    if F.ndim == 3 and F.shape[1:] == (2, 2):
        F = F.reshape(-1, 4)
    if F.ndim != 2 or F.shape[0] != n or F.shape[1] not in (4, 5):
        raise ValueError(f"p_F must have shape ({n}, 4), ({n}, 5) or ({n}, 2, 2) like p_x, "
                         f"got {np.shape(p_F)}")
    if not np.all(np.isfinite(F)):
        raise ValueError("p_F must be finite (found NaN or inf)")
    return F[:, :4]


def _as_grid(x_grid):
    """Return ``x_grid`` as a finite, 1D, increasing float64 array."""
    g = np.asarray(x_grid, dtype=np.float64)
    if g.ndim != 1 or g.size == 0:
        raise ValueError(f"x_grid must be a non-empty 1D array, got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError("x_grid must be finite")
    if np.any(np.diff(g) <= 0.0):
        raise ValueError("x_grid must be strictly increasing")
    return g


# ---------------------------------------------------------------------------------------
# Projection and main mass
# ---------------------------------------------------------------------------------------


def project_cloud(x, geometry):
    """Project a particle cloud onto the (runout, height) plane.

    Parameters
    ----------
    x : array_like, shape (N, 2) or (N, 3)
        ``(N, 2)`` is already (x or r, height) and is returned as float64. ``(N, 3)`` DEM
        positions (x runout, y up, z the thin or second horizontal direction, the axes of
        ``dem_reference/templates``) are projected.
    geometry : {"plane", "axisym"}
        ``"plane"``: a slab periodic in the thin direction z -> (x, y). ``"axisym"``: a
        quarter (or full) cylinder around the y axis -> (r = sqrt(x^2 + z^2), y).

    Returns
    -------
    ndarray, shape (N, 2), float64
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    arr = _as_cloud(x, name="x", ncols=(2, 3))
    if arr.shape[1] == 2:
        return arr.copy()
    if geometry == "plane":
        return np.column_stack((arr[:, 0], arr[:, 1]))
    return np.column_stack((np.hypot(arr[:, 0], arr[:, 2]), arr[:, 1]))


def project_velocity(x, v, geometry):
    """Project velocities onto the (runout, height) plane, as :func:`project_cloud` does
    the positions.

    ``(N, 2)`` velocities are returned as they are (copied); ``(N, 3)`` DEM velocities give
    (v_x, v_y) in the slab and (v_r, v_y) in the quarter cylinder, with the radial velocity
    v_r = (x v_x + z v_z) / r (0 on the axis).

    Parameters
    ----------
    x, v : array_like, shape (N, 3) (``v`` may be (N, 2))
    geometry : {"plane", "axisym"}

    Returns
    -------
    ndarray, shape (N, 2), float64
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    v = _as_cloud(v, name="v", ncols=(2, 3))
    if v.shape[1] == 2:
        return v.copy()
    if geometry == "plane":
        return v[:, :2].copy()
    x = _as_cloud(x, name="x", ncols=(3,))
    r = np.hypot(x[:, 0], x[:, 2])
    safe = np.where(r > 0, r, 1.0)
    v_r = np.where(r > 0, (x[:, 0] * v[:, 0] + x[:, 2] * v[:, 2]) / safe, 0.0)
    return np.column_stack((v_r, v[:, 1]))


def _main_mask(p_x, spacing, link, weights):
    """Boolean mask of the largest connected component (validated inputs).

    The components come from :func:`mpm.cloud_components` (points linked at distances
    <= ``link * spacing``, numbered in the order of their lowest index); they equal the
    graph of ``cKDTree.query_pairs`` put through scipy's ``connected_components``
    (``_main_mask_scipy``, kept as its twin for the tests) at a fifth of the cost or less
    (1,120 points: 0.18 ms against 0.7-1.4 ms).
    """
    n = p_x.shape[0]
    if n == 1:
        return np.ones(1, dtype=bool)
    r = link * spacing
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"link * spacing must be a positive finite distance, got {r!r}")
    try:
        labels, n_comp = cloud_components(p_x, r)
    except OverflowError:           # wider than 1e9 link distances: no cell grid for it
        return _main_mask_scipy(p_x, spacing, link, weights)
    return _largest(labels, n_comp, weights)


def _largest(labels, n_comp, weights):
    """Mask of the heaviest (or most numerous) component; ties: the lowest label."""
    size = np.bincount(labels, weights=weights, minlength=n_comp)
    return labels == np.argmax(size)


def _main_mask_scipy(p_x, spacing, link, weights):
    """``_main_mask`` from scipy's KD-tree and graph components (the tests' twin)."""
    n = p_x.shape[0]
    if n == 1:
        return np.ones(1, dtype=bool)
    pairs = cKDTree(p_x).query_pairs(link * spacing, output_type="ndarray")
    graph = csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    n_comp, labels = connected_components(graph, directed=False)
    return _largest(labels, n_comp, weights)


def main_mass(p_x, spacing, *, link=DEFAULT_LINK, mass=None):
    """Mask of the particles in the main mass (the largest connected component).

    Parameters
    ----------
    p_x : array_like, shape (N, 2)
    spacing : float
        Particle size d (> 0).
    link : float
        Neighbours are closer than or at ``link * spacing`` (> 0).
    mass : array_like, shape (N,), optional
        Weights: the main mass is then the heaviest component, not the most numerous.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    p_x = _as_cloud(p_x)
    spacing = _as_positive(spacing, "spacing")
    link = _as_positive(link, "link")
    weights = None if mass is None else _as_mass(mass, p_x.shape[0])
    return _main_mask(p_x, spacing, link, weights)


def connected_front(p_x, spacing, *, link=DEFAULT_LINK, origin=0.0, mass=None):
    """Front of the main mass: farthest connected particle plus half a spacing.

    Parameters
    ----------
    p_x : array_like, shape (N, 2)
    spacing : float
        Particle size d (> 0).
    link : float
        Neighbour distance in spacings (default 1.5).
    origin : float
        x of the back wall / axis; the front is returned measured from it.
    mass : array_like, shape (N,), optional
        Pick the main mass by mass instead of by count.

    Returns
    -------
    float
        ``max(x of the main mass) + spacing / 2 - origin``: a rectangle [0, L] of particles
        at ((i + 0.5) d) reads L. Detached particles ahead (DEM's rolling grains, MPM's
        splashed particles) are ignored.

    References
    ----------
    .. [1] docs/references.md, "Definitions": the farthest particle still connected to the main
       mass, as DEM studies use "at least one contact with the main mass".
    """
    p_x = _as_cloud(p_x)
    spacing = _as_positive(spacing, "spacing")
    origin = _as_finite(origin, "origin")
    mask = main_mass(p_x, spacing, link=link, mass=mass)
    return _front_of(p_x[mask], spacing) - origin


def _as_finite(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def percentile_front(p_x, q=DEFAULT_PERCENTILE, *, mass=None, spacing=0.0):
    """Mass-weighted ``q``-th percentile of x, plus half a spacing.

    Every particle counts, detached or not. The percentile is the inverse of the weighted
    cumulative distribution: the smallest particle x such that at least ``q`` % of the mass
    lies at or behind it (numpy's ``inverted_cdf``). ``q = 100`` gives the farthest particle.

    Parameters
    ----------
    p_x : array_like, shape (N, 2)
    q : float
        Percentile in [0, 100] (default 99; docs/references.md suggests 98 or 99).
    mass : array_like, shape (N,), optional
        Weights (default: equal).
    spacing : float
        Particle size d (>= 0); d / 2 is added, as for :func:`connected_front`.

    Returns
    -------
    float
    """
    p_x = _as_cloud(p_x)
    q = _as_finite(q, "q")
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"q must be in [0, 100], got {q!r}")
    spacing = _as_positive(spacing, "spacing", allow_zero=True)
    weights = _as_mass(mass, p_x.shape[0])
    return _percentile_x(p_x[:, 0], weights, q) + 0.5 * spacing


def _percentile_x(x, weights, q):
    order = np.argsort(x, kind="stable")
    cum = np.cumsum(weights[order])
    target = q / 100.0 * cum[-1]
    k = np.searchsorted(cum, target * (1.0 - 1e-12), side="left")
    return float(x[order][min(k, x.size - 1)])


GRAIN_STEP = 16        # window centres per window width in grain_front
#: The angle [rad] a DEM quarter cylinder spans (dem_reference/templates/axisym.in): its grains'
#: volumes per radian are V / (pi / 2).
QUARTER = 0.5 * np.pi


def grain_window(grain, spacing):
    """The grain-scale window l = max(grain, spacing) [m]: the width of :func:`grain_front`'s
    windows and of the harness's H_inf bins, so that a cloud coarser than its grains is read
    on its own spacing."""
    return max(grain, spacing)


def grain_front(p_x, volume, spacing, grain, *, geometry="plane", mass=None,
                link=DEFAULT_LINK):
    """Grain-scale front: where the deposit, averaged over one grain, is half a grain thick.

    With the window width l = max(grain, spacing), the main mass linked within ``link * l``
    (not ``link * spacing``: the points of a stretched MPM layer can lie farther apart than
    the particle spacing while the material is continuous at the grain scale), and the bulk
    thickness of a window [c - l/2, c + l/2] the main mass's bulk volume in it over the
    window's footprint (l in plane strain, (b^2 - a^2) / 2 per radian in r-z, a = max(c - l/2,
    0), b = c + l/2), the front is the far edge c + l/2 of the farthest window (centres l/2 +
    k l / 16) whose thickness is at least l / 2.

    So a film thinner than half a grain, which an MPM cloud finer than the grains can carry
    and the grains cannot, does not count, nor a particle whose link to the main mass flickers
    as the deposit settles; a DEM grain layer reads ~0.9 d thick, so for the grains this front
    is their connected front within ~2 % (benchmarks/results/convergence.md, session 9).

    Parameters
    ----------
    p_x : array_like, shape (N, 2)
    volume : array_like, shape (N,)
        Each particle's volume at the deposit's bulk density (> 0 in sum): per metre of slab
        in plane strain, per radian in r-z (an MPM particle's mass / the bulk density; a
        grain's volume / the packing fraction / the slab width or the angle spanned).
    spacing : float
        Particle size (> 0): the MPM spacing or the grain diameter.
    grain : float
        The grain diameter d the material stands for (> 0).
    geometry : {"plane", "axisym"}
    mass : array_like, shape (N,), optional
        Pick the main mass by mass.
    link : float
        Neighbour distance in window widths (default 1.5).

    Returns
    -------
    float
        The front (x of the back wall / axis = 0). A main mass nowhere half a window thick
        (a cloud of a few particles) has the front of its points, ``max x + spacing / 2``.

    References
    ----------
    .. [1] docs/references.md, "Definitions".
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    p_x = _as_cloud(p_x)
    spacing = _as_positive(spacing, "spacing")
    grain = _as_positive(grain, "grain")
    link = _as_positive(link, "link")
    vol = np.asarray(volume, dtype=np.float64)
    if vol.shape != (p_x.shape[0],) or not np.all(np.isfinite(vol)) or np.any(vol < 0) \
            or not vol.sum() > 0:
        raise ValueError(f"volume must be ({p_x.shape[0]},) finite, >= 0 and not all zero")
    ell = grain_window(grain, spacing)
    weights = None if mass is None else _as_mass(mass, p_x.shape[0])
    mask = _main_mask(p_x, ell, link, weights)
    x, vol = p_x[mask, 0], vol[mask]
    order = np.argsort(x, kind="stable")
    xs, cum = x[order], np.concatenate(([0.0], np.cumsum(vol[order])))
    centres = 0.5 * ell + np.arange(int(np.ceil(max(xs[-1], 0.0) / ell * GRAIN_STEP)) + 1) \
        * (ell / GRAIN_STEP)
    lo = np.searchsorted(xs, centres - 0.5 * ell, side="left")
    hi = np.searchsorted(xs, centres + 0.5 * ell, side="right")
    if geometry == "plane":
        footprint = np.full(centres.shape, ell)
    else:
        a, b = np.maximum(centres - 0.5 * ell, 0.0), centres + 0.5 * ell
        footprint = 0.5 * (b * b - a * a)
    covered = np.flatnonzero((cum[hi] - cum[lo]) / footprint >= 0.5 * ell)
    if covered.size == 0:
        return _front_of(p_x[mask], spacing)
    return float(centres[covered[-1]] + 0.5 * ell)


# ---------------------------------------------------------------------------------------
# Surface profile and height at the wall
# ---------------------------------------------------------------------------------------


def _surface(p_x, spacing, x_grid):
    """Upper envelope of the particle squares at the grid points (validated inputs).

    Particle p covers grid point k when ``|x_k - x_p| <= d / 2``; ``h_k`` is the largest
    ``z_p + d / 2`` over the particles covering k, 0 when none does.
    """
    half = 0.5 * spacing * (1.0 + _COVER_SLACK)
    lo = np.searchsorted(x_grid, p_x[:, 0] - half, side="left")
    hi = np.searchsorted(x_grid, p_x[:, 0] + half, side="right")
    count = hi - lo
    particle = np.repeat(np.arange(p_x.shape[0]), count)
    start = np.repeat(lo, count)
    offset = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    h = np.zeros(x_grid.size)
    np.maximum.at(h, start + offset, p_x[particle, 1] + 0.5 * spacing)
    return h


#: corners of the reference square [-1, 1]^2 in cyclic order (the parallelogram's edges join
#: consecutive corners)
_CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
_IDENTITY = np.array([1.0, 0.0, 0.0, 1.0])


def _reach(F, spacing):
    """Half the x-extent of each particle domain: (|F_xx| + |F_xy|) d / 2 (d / 2 without F)."""
    if F is None:
        return 0.5 * spacing
    return 0.5 * spacing * (np.abs(F[:, 0]) + np.abs(F[:, 1]))


def _surface_domains(p_x, spacing, F, x_grid):
    """Upper envelope of the particle domains x_p + F [-d/2, d/2]^2 at the grid points
    (validated inputs; vectorised over the (particle, grid point) pairs).

    Particle p covers grid point k when x_k lies within its domain's x-extent (with the
    square rule's slack); its height there is the highest of its four edges' z at x_k over
    the edges that span x_k (a vertical edge gives its top). ``h_k`` is the largest over the
    particles covering k, 0 when none does. With F = I this is :func:`_surface` exactly.
    """
    n = p_x.shape[0]
    corner = p_x[:, None, :] + 0.5 * spacing * np.einsum(
        "pab,kb->pka", F.reshape(n, 2, 2), _CORNERS)                    # (n, 4, 2)
    slack = 0.5 * spacing * _COVER_SLACK
    reach = _reach(F, spacing) + slack
    lo = np.searchsorted(x_grid, p_x[:, 0] - reach, side="left")
    hi = np.searchsorted(x_grid, p_x[:, 0] + reach, side="right")
    count = hi - lo
    particle = np.repeat(np.arange(n), count)
    k = np.repeat(lo, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    xk = x_grid[k]
    a = corner[particle]                                                 # (m, 4, 2)
    b = np.roll(a, -1, axis=1)
    ax, az, bx, bz = a[..., 0], a[..., 1], b[..., 0], b[..., 1]
    dx = bx - ax
    x = xk[:, None]
    spans = (x >= np.minimum(ax, bx) - slack) & (x <= np.maximum(ax, bx) + slack)
    flat = np.abs(dx) <= slack                                           # a vertical edge
    t = np.clip((x - ax) / np.where(flat, 1.0, dx), 0.0, 1.0)
    z = np.where(flat, np.maximum(az, bz), az + t * (bz - az))
    top = np.where(spans, z, -np.inf).max(axis=1)
    h = np.zeros(x_grid.size)
    np.maximum.at(h, k, np.maximum(top, 0.0))
    return h


def continuum_domains(F, link=DEFAULT_LINK):
    """Which particle domains are a continuum's, for the surface: ``det F > 0`` and every
    corner of x_p + F [-d/2, d/2]^2 within ``link`` spacings of x_p vertically
    (``|F_yx| + |F_yy| <= 2 link``).

    A domain that reaches higher above (or lower below) its point than a neighbour link
    is not the material's shape there: it is a particle that left the continuum and kept
    integrating a velocity gradient it no longer shares (pure FLIP; in the seed preset's
    free-slip a = 1.4 run F = [[-533, 13], [252, -6.3]], a domain 126 d high on a layer
    2 d thick, which put H_inf at 4.36 L0), or one turned inside out (det F <= 0). Such a
    particle is drawn by its square (the rule for clouds without F). Horizontal stretching
    is not limited: the spreading deposit's domains reach 4-35 spacings along x (the
    default campaign's pure-FLIP MPM runs), and reading them is what the domain rule is for.
    Limits of the rule: it tests the vertical reach only, so a layer stretched s times
    along a slope theta falls back once s sin(theta) > 2 link (the surface there is then the
    points' squares'), and a runaway particle whose F grew along x alone is kept and paints
    its height along x. In the default campaign's runs (session 8) H_inf is unchanged to the
    last digit; 26 of 1440 (a = 1.4) and 179 of 2752 (a = 2.7) plane particles fall back,
    none at a <= 0.7, and at a = 2.7 the raw domains would put a 1.28 L0 spike at 2.61 L0
    where the rule reads 0.45 L0.

    Parameters
    ----------
    F : ndarray, shape (N, 4)
        In-plane deformation gradients (xx, xy, yx, yy), validated.
    link : float
        The neighbour distance in spacings (the main mass's).

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    det = F[:, 0] * F[:, 3] - F[:, 1] * F[:, 2]
    return (det > 0.0) & (np.abs(F[:, 2]) + np.abs(F[:, 3]) <= 2.0 * link)


def _envelope(p_x, spacing, F, x_grid, link=DEFAULT_LINK):
    """The surface of the main mass at ``x_grid``: domains when F is given (squares for the
    particles whose domain is not a continuum's, :func:`continuum_domains`), squares if not."""
    if F is None:
        return _surface(p_x, spacing, x_grid)
    F = np.where(continuum_domains(F, link)[:, None], F, _IDENTITY)
    return _surface_domains(p_x, spacing, F, x_grid)


def _front_of(main, spacing):
    """The farthest x of the main mass's squares (the module's "Particle domain": never the
    domains' reach)."""
    return float(np.max(main[:, 0]) + 0.5 * spacing)


def _default_grid(front, spacing):
    """Bin centres (i + 0.5) d from the wall up to the front (every centre <= front).

    The front is the farthest particle plus d / 2, so the last centre is always covered by
    that particle: the default profile never ends on a spurious zero.
    """
    n = max(1, int(np.floor(front / spacing + 0.5 + 1e-9)))
    return (np.arange(n) + 0.5) * spacing


def surface_profile(p_x, spacing, *, x_grid=None, mass=None, link=DEFAULT_LINK, p_F=None):
    """Surface height h(x) of the main mass.

    Parameters
    ----------
    p_x : array_like, shape (N, 2)
    spacing : float
        Particle size d (> 0).
    x_grid : array_like, optional
        Increasing x at which to read h. Default: the centres ``(i + 0.5) d`` of bins of
        width d from the wall (x = 0), every centre at or behind the connected front.
    mass : array_like, shape (N,), optional
        Only used to pick the main mass (see :func:`main_mass`).
    link : float
        Neighbour distance in spacings.
    p_F : array_like, shape (N, 4) or (N, 5), optional
        Deformation gradients: the surface is then the upper envelope of the particle
        domains x_p + F [-d/2, d/2]^2 (the default grid still ends at the points' front).

    Returns
    -------
    x : ndarray
        The grid.
    h : ndarray
        The surface height: the top of the highest particle square covering x, i.e.
        ``max z_p + d / 2`` over the main-mass particles with ``|x - x_p| <= d / 2``, so a
        flat layer of rows at (j + 0.5) d reads its thickness H. ``h = 0`` where no particle
        of the main mass covers x. With ``p_F``: the highest domain top over the domains
        that span x.
    """
    p_x = _as_cloud(p_x)
    spacing = _as_positive(spacing, "spacing")
    F = _as_deformation(p_F, p_x.shape[0])
    mask = main_mass(p_x, spacing, link=link, mass=mass)
    main, F = p_x[mask], None if F is None else F[mask]
    if x_grid is None:
        grid = _default_grid(_front_of(main, spacing), spacing)
    else:
        grid = _as_grid(x_grid)
    return grid, _envelope(main, spacing, F, grid, link)


def height_at_wall(p_x, spacing, *, mass=None, link=DEFAULT_LINK, bins=WALL_BINS, p_F=None,
                   bin_width=None):
    """H_inf: the surface height next to the symmetry wall / axis (x = 0).

    The median of :func:`surface_profile` at the first ``bins`` bin centres x = (i + 1/2) w,
    i = 0 .. bins - 1, w = ``bin_width`` (default the spacing d; the harness passes the
    grain-scale window max(grain, d), so that both engines read the same width next to the
    wall: at 64 cells across L0 three MPM spacings are half a grain, and the plane a = 2.7
    deposit carries a strip 1-3 spacings wide at the wall 0.13 L0 above the flat top beside
    it, benchmarks/results/convergence.md, session 10). One column of particles or grains at
    the wall can sit out of line with the rest (an MPM particle column squeezed against the
    mirror wall, a DEM grain lodged at the back wall): measured on the plane a = 2.7 demo
    run, the first bin alone read 0.65 L0 where the next two read 1.08 and 0.93 L0. The
    median of three bins follows the deposit, not that one column; on a sloped heap it reads
    the height at x = d, within d of the wall value. With ``p_F`` the profile is that of the
    particle domains: an MPM particle squeezed into a column off the wall is stretched
    across the strip it came from, and its domain covers the bins its point does not
    (benchmarks/results/deposit_height.md).

    Returns
    -------
    float
        The median height (0 if no particle lies near the wall).
    """
    p_x = _as_cloud(p_x)
    spacing = _as_positive(spacing, "spacing")
    if not isinstance(bins, (int, np.integer)) or bins < 1:
        raise ValueError(f"bins must be a positive integer, got {bins!r}")
    x_grid = (np.arange(bins) + 0.5) * _bin_width(bin_width, spacing)
    _, h = surface_profile(p_x, spacing, x_grid=x_grid, mass=mass, link=link, p_F=p_F)
    return float(np.median(h))


def _bin_width(bin_width, spacing):
    return spacing if bin_width is None else _as_positive(bin_width, "bin_width")


def front_and_wall_height(p_x, spacing, *, mass=None, link=DEFAULT_LINK, bins=WALL_BINS,
                          p_F=None, bin_width=None):
    """``(connected_front(...), height_at_wall(...))`` of one cloud with the main mass found
    once (the two together are a series row; the connectivity search is most of their cost).
    """
    p_x = _as_cloud(p_x)
    spacing = _as_positive(spacing, "spacing")
    if not isinstance(bins, (int, np.integer)) or bins < 1:
        raise ValueError(f"bins must be a positive integer, got {bins!r}")
    F = _as_deformation(p_F, p_x.shape[0])
    mask = main_mass(p_x, spacing, link=link, mass=mass)
    main, F = p_x[mask], None if F is None else F[mask]
    x_grid = (np.arange(bins) + 0.5) * _bin_width(bin_width, spacing)
    return (_front_of(main, spacing), float(np.median(_envelope(main, spacing, F, x_grid, link))))


# ---------------------------------------------------------------------------------------
# Stop time
# ---------------------------------------------------------------------------------------


class StopTime(NamedTuple):
    """Result of :func:`front_stop`.

    Attributes
    ----------
    t_stop : float
        The stop time; the last time of the series when ``stopped`` is False.
    stopped : bool
        Whether the front was at rest (within ``threshold`` of its final value) for at
        least ``rest`` before the end of the series.
    threshold : float
        The distance used, ``max(atol, tol * |front[-1] - front[0]|)``.
    """

    t_stop: float
    stopped: bool
    threshold: float


def _as_series(t, front):
    t = np.asarray(t, dtype=np.float64)
    front = np.asarray(front, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1D array of at least 2 times, got shape {t.shape}")
    if front.shape != t.shape:
        raise ValueError(f"front must have the shape of t {t.shape}, got {front.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite")
    if not np.all(np.isfinite(front)):
        raise ValueError("front must be finite")
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("t must be strictly increasing")
    return t, front


def front_stop(t, front, *, tol=0.01, atol=0.0, rest=None):
    """When the front stops: the first time after which it stays near its final value.

    Rule: with ``threshold = max(atol, tol * |front[-1] - front[0]|)``, ``t_stop`` is the
    first output time from which every later ``|front - front[-1]| <= threshold``. The
    front has *stopped* when that leaves at least ``rest`` of the series after ``t_stop``;
    otherwise it is still moving at the end and ``t_stop`` is the last time (never NaN).

    Parameters
    ----------
    t : array_like, shape (n,)
        Output times, strictly increasing, t = 0 at release.
    front : array_like, shape (n,)
        Front position at those times.
    tol : float
        Tolerance relative to the total advance of the front (default 1 %).
    atol : float
        Absolute floor on the tolerance, in length units. A particle front moves in steps
        of a particle, so pass e.g. ``atol=spacing`` for MPM and DEM fronts.
    rest : float, optional
        How long the front must stay within the threshold before the end of the series to
        count as stopped. Default: 10 % of the series duration.

    Returns
    -------
    StopTime
        ``(t_stop, stopped, threshold)``. A front that never moves is stopped at ``t[0]``.
    """
    t, front = _as_series(t, front)
    tol = _as_positive(tol, "tol", allow_zero=True)
    atol = _as_positive(atol, "atol", allow_zero=True)
    duration = t[-1] - t[0]
    rest = 0.1 * duration if rest is None else _as_positive(rest, "rest", allow_zero=True)
    threshold = max(atol, tol * abs(front[-1] - front[0]))
    away = np.nonzero(np.abs(front - front[-1]) > threshold)[0]
    k = 0 if away.size == 0 else away[-1] + 1
    t_stop = float(t[k])
    stopped = bool(t[-1] - t_stop >= rest)
    return StopTime(t_stop if stopped else float(t[-1]), stopped, float(threshold))


def stop_time(t, front, *, tol=0.01, atol=0.0, rest=None):
    """The stop time of :func:`front_stop` alone (the last time if the front never stops).

    Use :func:`front_stop` to learn whether it stopped.
    """
    return front_stop(t, front, tol=tol, atol=atol, rest=rest).t_stop


# ---------------------------------------------------------------------------------------
# The bundle
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Extraction:
    """Everything :func:`extract` reads from one particle cloud.

    Attributes
    ----------
    front : float
        Connected front (main mass), :func:`connected_front`.
    front_grain : float or None
        Grain-scale front, :func:`grain_front` (None unless ``volume`` and ``grain`` were
        given).
    front_percentile : float
        Mass-weighted ``q``-th percentile front over every particle.
    H_inf : float
        Surface height at the wall, :func:`height_at_wall`.
    profile : (ndarray, ndarray)
        ``(x, h)`` of :func:`surface_profile` on its default grid.
    spacing, q, link : float
        The particle size and the settings used.
    n_particles, n_main : int
        Particles in the cloud and in the main mass.
    geometry : str
    """

    front: float
    front_grain: float | None
    front_percentile: float
    H_inf: float
    profile: tuple
    spacing: float
    q: float
    link: float
    n_particles: int
    n_main: int
    geometry: str


def extract(p_x, spacing, *, mass=None, geometry="plane", q=DEFAULT_PERCENTILE,
            link=DEFAULT_LINK, p_F=None, volume=None, grain=None):
    """Front, percentile front, H_inf and profile of one cloud, with one main-mass search.

    Parameters
    ----------
    p_x : array_like, shape (N, 2) or (N, 3)
        Particle positions; 3D clouds are projected with :func:`project_cloud`.
    spacing : float
        Particle size d (> 0).
    mass : array_like, shape (N,), optional
        Weights for the main mass and the percentile front.
    geometry : {"plane", "axisym"}
    q : float
        Percentile of the percentile front (default 99).
    link : float
        Neighbour distance in spacings.
    p_F : array_like, shape (N, 4) or (N, 5), optional
        Deformation gradients of an MPM cloud: H_inf and profile from the particle
        domains (the module's "Particle domain"); both fronts stay the points'.
    volume, grain : array_like (N,) and float, optional
        Bulk volumes and grain diameter: with both, ``front_grain`` is
        :func:`grain_front` (same ``geometry``, ``mass`` and ``link``) and H_inf is read on
        bins of max(grain, spacing) (:func:`height_at_wall`'s ``bin_width``).

    Returns
    -------
    Extraction
    """
    p_x = project_cloud(p_x, geometry)
    spacing = _as_positive(spacing, "spacing")
    link = _as_positive(link, "link")
    weights = _as_mass(mass, p_x.shape[0])
    F = _as_deformation(p_F, p_x.shape[0])
    mask = _main_mask(p_x, spacing, link, None if mass is None else weights)
    main, F = p_x[mask], None if F is None else F[mask]
    front = _front_of(main, spacing)
    grid = _default_grid(front, spacing)
    if (volume is None) != (grain is None):
        raise ValueError("volume and grain go together (the grain-scale front needs both)")
    front_grain = None if volume is None else grain_front(
        p_x, volume, spacing, grain, geometry=geometry, mass=mass, link=link)
    wall = (np.arange(WALL_BINS) + 0.5) * (spacing if grain is None else grain_window(grain, spacing))
    return Extraction(
        front=front,
        front_grain=front_grain,
        front_percentile=percentile_front(p_x, q, mass=weights, spacing=spacing),
        H_inf=float(np.median(_envelope(main, spacing, F, wall, link))),
        profile=(grid, _envelope(main, spacing, F, grid, link)),
        spacing=spacing,
        q=float(q),
        link=link,
        n_particles=int(p_x.shape[0]),
        n_main=int(main.shape[0]),
        geometry=geometry,
    )
