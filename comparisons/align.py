"""Nondimensional forms and distances between two runs (MPM, DEM or a law).

Axes follow ``docs/references.md``: lengths over L0 (x / L0, h / L0), times over
tau_c = sqrt(H0 / g). A profile is a pair ``(x, h)`` of 1D arrays as returned by
:func:`comparisons.profiles.surface_profile`; a front curve is a pair ``(t, front)``.

Putting a profile on another grid interpolates linearly inside its own x range, holds its
first value towards the wall (x below its first point) and is **zero beyond its last
point** (beyond the front: no material).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import interp1d

from comparisons import case
from comparisons.case import GRAVITY

__all__ = [
    "time_scale",
    "nondim_length",
    "nondim_time",
    "nondim_profile",
    "nondim_front",
    "resample_profile",
    "common_grid",
    "profile_distance",
    "front_curve_distance",
]


def _positive(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _curve(x, y, name, *, increasing=True):
    """Validate a curve: two finite 1D arrays of equal length >= 2, x increasing."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.size < 2 or y.shape != x.shape:
        raise ValueError(
            f"{name} must be two 1D arrays of equal length >= 2, got {x.shape} and {y.shape}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError(f"{name} must be finite")
    if increasing and np.any(np.diff(x) <= 0.0):
        raise ValueError(f"{name}: its abscissa must be strictly increasing")
    return x, y


def _profile(prof, name):
    try:
        x, h = prof
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (x, h) of 1D arrays") from None
    return _curve(x, h, name)


def time_scale(H0, *, g=GRAVITY):
    """tau_c = sqrt(H0 / g), s (:func:`comparisons.case.time_scale`)."""
    return case.time_scale(_positive(H0, "H0"), _positive(g, "g"))


def nondim_length(x, L0):
    """x / L0."""
    return np.asarray(x, dtype=np.float64) / _positive(L0, "L0")


def nondim_time(t, H0, *, g=GRAVITY):
    """t / sqrt(H0 / g)."""
    return np.asarray(t, dtype=np.float64) / time_scale(H0, g=g)


def nondim_profile(prof, L0):
    """``(x / L0, h / L0)`` of a profile ``(x, h)``."""
    x, h = _profile(prof, "prof")
    L0 = _positive(L0, "L0")
    return x / L0, h / L0


def nondim_front(t, front, L0, H0, *, g=GRAVITY):
    """``(t / tau_c, front / L0)`` of a front curve."""
    t, front = _curve(t, front, "front curve (t, front)")
    return nondim_time(t, H0, g=g), nondim_length(front, L0)


def resample_profile(prof, x_grid):
    """Profile ``(x, h)`` read at ``x_grid``: linear inside, h[0] towards the wall, 0 beyond.

    Returns
    -------
    ndarray
        h at ``x_grid``.
    """
    x, h = _profile(prof, "prof")
    f = interp1d(x, h, kind="linear", bounds_error=False, fill_value=(h[0], 0.0),
                 assume_sorted=True)
    return f(np.asarray(x_grid, dtype=np.float64))


def common_grid(prof_a, prof_b, *more, dx=None):
    """A regular grid covering every profile given, from the smallest first x to the largest
    last x.

    Parameters
    ----------
    prof_a, prof_b, *more : (x, h)
        Two profiles or more (named ``prof_a``, ``prof_b``, ``prof_c``, ... in errors).
    dx : float, optional
        Grid step; default the finest of the profiles' smallest steps.

    Returns
    -------
    ndarray
        Includes both end points.
    """
    xs = [_profile(prof, f"prof_{chr(ord('a') + k)}")[0]
          for k, prof in enumerate((prof_a, prof_b, *more))]
    if dx is None:
        dx = min(np.diff(x).min() for x in xs)
    dx = _positive(dx, "dx")
    lo, hi = min(x[0] for x in xs), max(x[-1] for x in xs)
    n = int(np.ceil((hi - lo) / dx - 1e-9)) + 1
    return np.linspace(lo, hi, max(n, 2))


def profile_distance(prof_a, prof_b, H0, *, x_grid=None):
    """Mean and max of ``|h_a - h_b| / H0`` on a common grid.

    Parameters
    ----------
    prof_a, prof_b : (x, h)
        Two surface profiles in the length unit of H0 (for profiles already over L0, pass
        the aspect ratio a as H0).
    H0 : float
        Initial column height (> 0), the normalisation.
    x_grid : array_like, optional
        Grid to compare on; default :func:`common_grid` (the union of both supports, so a
        deposit that runs farther counts where the other reads 0).

    Returns
    -------
    mean_abs, max_abs : float
        Mean over the (regular) grid points and maximum of the normalised difference.
    """
    H0 = _positive(H0, "H0")
    grid = common_grid(prof_a, prof_b) if x_grid is None else np.asarray(x_grid, float)
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)):
        raise ValueError("x_grid must be a non-empty finite 1D array")
    diff = np.abs(resample_profile(prof_a, grid) - resample_profile(prof_b, grid)) / H0
    return float(diff.mean()), float(diff.max())


def _pair(value, name):
    """A scale given once for both runs, or as ``(value_a, value_b)``."""
    if np.ndim(value) == 0:
        v = _positive(value, name)
        return v, v
    if np.shape(value) != (2,):
        raise ValueError(f"{name} must be a number or a pair (for run a, run b)")
    return _positive(value[0], name), _positive(value[1], name)


def front_curve_distance(t_a, f_a, t_b, f_b, L0, *, H0=None, g=GRAVITY, n=201):
    """Mean and max of ``|f_a / L0 - f_b / L0|`` over the common nondimensional time range.

    Parameters
    ----------
    t_a, f_a, t_b, f_b : array_like
        Two front curves (time increasing).
    L0 : float or (float, float)
        Column length, one for both runs or one per run.
    H0 : float or (float, float), optional
        Column height(s): times become t / sqrt(H0 / g) per run. Without H0 the times are
        compared as given (they must then share one unit or already be nondimensional).
    g : float
        Gravity.
    n : int
        Number of regular time samples on the common range (>= 2).

    Returns
    -------
    mean_abs, max_abs : float

    Raises
    ------
    ValueError
        When the two time ranges do not overlap.
    """
    t_a, f_a = _curve(t_a, f_a, "front curve a (t_a, f_a)")
    t_b, f_b = _curve(t_b, f_b, "front curve b (t_b, f_b)")
    La, Lb = _pair(L0, "L0")
    if H0 is not None:
        Ha, Hb = _pair(H0, "H0")
        t_a, t_b = nondim_time(t_a, Ha, g=g), nondim_time(t_b, Hb, g=g)
    lo, hi = max(t_a[0], t_b[0]), min(t_a[-1], t_b[-1])
    if not hi > lo:
        raise ValueError(
            f"the front curves share no time range: a spans [{t_a[0]:g}, {t_a[-1]:g}], "
            f"b spans [{t_b[0]:g}, {t_b[-1]:g}]"
        )
    if int(n) < 2:
        raise ValueError(f"n must be >= 2, got {n!r}")
    t = np.linspace(lo, hi, int(n))
    diff = np.abs(np.interp(t, t_a, f_a) / La - np.interp(t, t_b, f_b) / Lb)
    return float(diff.mean()), float(diff.max())
