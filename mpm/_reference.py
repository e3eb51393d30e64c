"""Numpy twins of the C kernels in ``mpm/src`` (docs/design.md, conventions).

Slow, vectorised, written from the same equations (docs/numerics.md) and compared with
the C kernels on random inputs by ``tests/test_kernels.py``. Arguments mirror the C
functions: ``particles`` is (x, v, stress, mass, vol0, J, C[, F]) and ``settings`` the dict built by
:class:`mpm.solver.Simulation`. Nothing here is used by a run.
"""
from __future__ import annotations

import numpy as np

from . import _core

# the codes of the settings dict, as the C extension defines them (mpm/src/mpm.h)
LINEAR, QUADRATIC = _core.SHAPE_LINEAR, _core.SHAPE_QUADRATIC
FLIP, APIC = _core.TRANSFER_FLIP, _core.TRANSFER_APIC
PLANE, AXISYM = _core.GEOM_PLANE, _core.GEOM_AXISYM
ELASTIC, MU_I, DRUCKER_PRAGER = _core.MODEL_ELASTIC, _core.MODEL_MU_I, _core.MODEL_DRUCKER_PRAGER
YIELD_SHAPE_MOHR_COULOMB = _core.YIELD_SHAPE_MOHR_COULOMB
NONLOCAL = _core.MODEL_NONLOCAL   # the stress update leaves the trial stress (fluidity_update below)
NO_SLIP, COULOMB, FREE_SLIP = _core.BASE_NO_SLIP, _core.BASE_COULOMB, _core.BASE_FREE_SLIP


def shape_1d(shape, xg):
    """First node, weights and derivatives (per grid unit) of positions ``xg`` in grid units.

    Linear: N = 1 - |u| on |u| < 1. Quadratic B-spline: N = 3/4 - u^2 on |u| < 1/2,
    (3/2 - |u|)^2 / 2 on 1/2 <= |u| < 3/2 (u = distance to the node in cells).
    """
    xg = np.asarray(xg, dtype=float)
    if shape == LINEAR:
        base = np.floor(xg)
        f = xg - base
        w = np.stack([1 - f, f, np.zeros_like(f)], axis=-1)
        dw = np.stack([-np.ones_like(f), np.ones_like(f), np.zeros_like(f)], axis=-1)
        return base.astype(int), w, dw
    base = np.floor(xg - 0.5)
    f = xg - base
    w = np.stack([0.5 * (1.5 - f) ** 2, 0.75 - (f - 1) ** 2, 0.5 * (f - 0.5) ** 2], axis=-1)
    dw = np.stack([-(1.5 - f), -2 * (f - 1), f - 0.5], axis=-1)
    return base.astype(int), w, dw


def shape_weights(p_x, s):
    """Twin of ``_core.shape_weights``: base (n,2), w (n,2,3), dw (n,2,3) [1/m]."""
    inv_h = 1.0 / s["h"]                       # as the C kernels: multiply by 1/h
    bx, wx, dwx = shape_1d(s["shape"], (p_x[:, 0] - s["ox"]) * inv_h)
    by, wy, dwy = shape_1d(s["shape"], (p_x[:, 1] - s["oy"]) * inv_h)
    return (np.stack([bx, by], axis=1), np.stack([wx, wy], axis=1),
            np.stack([dwx, dwy], axis=1) * inv_h)


def _stencil(p_x, s):
    """Node indices (n,9), weights N (n,9), gradients (n,9,2) and node offsets x_I - x_p
    (n,9,2) of every particle."""
    base, w, dw = shape_weights(p_x, s)
    sup = 2 if s["shape"] == LINEAR else 3
    a, b = np.meshgrid(np.arange(sup), np.arange(sup), indexing="xy")
    a, b = a.ravel(), b.ravel()
    idx = (base[:, 1, None] + b) * s["nx"] + base[:, 0, None] + a
    N = w[:, 0, a] * w[:, 1, b]
    grad = np.stack([dw[:, 0, a] * w[:, 1, b], w[:, 0, a] * dw[:, 1, b]], axis=-1)
    h = s["h"]
    off = np.stack([s["ox"] + base[:, 0, None] * h - p_x[:, 0, None] + a * h,
                    s["oy"] + base[:, 1, None] * h - p_x[:, 1, None] + b * h], axis=-1)
    return idx, N, grad, off


def p2g(particles, s):
    """Twin of ``_core.p2g``: returns g_node (nx*ny, 5) = mass, momentum (with the APIC
    affine term m C (x_I - x_p) when ``transfer`` is APIC), internal force plus gravity."""
    x, v, st, mass, vol0, J, C = particles[:7]
    idx, N, grad, off = _stencil(x, s)
    vel = v[:, None, :] + (np.einsum("pab,pkb->pka", C.reshape(-1, 2, 2), off)
                           if s["transfer"] == APIC else 0.0)
    vol = J * vol0
    nn = s["nx"] * s["ny"]
    g = np.zeros((nn, 5))
    fx = -vol[:, None] * (st[:, 0, None] * grad[..., 0] + st[:, 2, None] * grad[..., 1])
    fy = -vol[:, None] * (st[:, 2, None] * grad[..., 0] + st[:, 1, None] * grad[..., 1]) \
        - (mass * s["gravity"])[:, None] * N
    if s["geometry"] == AXISYM:
        fx = fx - (vol * st[:, 3] / x[:, 0])[:, None] * N
        if s["shape"] == QUADRATIC:              # the radial quadrature's correction (p2g.c)
            area = vol / x[:, 0]
            base, w, dw = shape_weights(x, s)
            wrr = np.array([1.0, -2.0, 1.0])
            a, b = np.meshgrid(np.arange(3), np.arange(3), indexing="xy")
            Nrr = wrr[a.ravel()][None, :] * w[:, 1, b.ravel()] / s["h"] ** 2
            fx = fx - (area ** 2 / 24 * (2 * st[:, 0] + st[:, 3]))[:, None] * Nrr
    for col, val in enumerate([mass[:, None] * N, mass[:, None] * N * vel[..., 0],
                               mass[:, None] * N * vel[..., 1], fx, fy]):
        np.add.at(g[:, col], idx.ravel(), val.ravel())
    return g


MIRROR_X = np.array([1.0, -1.0, 1.0, -1.0, 1.0])
MIRROR_Y_SLIP = np.array([1.0, 1.0, -1.0, 1.0, -1.0])
MIRROR_Y_STICK = np.array([1.0, -1.0, -1.0, -1.0, -1.0])


def grid_update(g_node, s, t=0.0):
    """Twin of ``_core.grid_update``: mirror folds, velocities, walls, gate, ghost mirrors;
    returns the updated copy."""
    nx, ny, h, dt = s["nx"], s["ny"], s["h"], s["dt"]
    g = g_node.copy().reshape(ny, nx, 5)
    i0 = int(round((s["x_lo"] - s["ox"]) / h))
    j0 = int(round((s["y_lo"] - s["oy"]) / h))
    my = MIRROR_Y_STICK if s["base"] == NO_SLIP else MIRROR_Y_SLIP
    gi = (s["gate_x"] - s["ox"]) / h if np.isfinite(s["gate_x"]) else np.nan
    ig = int(round(gi)) if (np.isfinite(gi) and s["gate_y0"] == -np.inf
                            and abs(gi - round(gi)) < 1e-9) else -1
    gate_ks = [k for k in range(1, i0 + 1) if ig - k > i0] if ig > 0 else []
    for k in range(1, i0 + 1):
        g[:, i0 + k] += MIRROR_X * g[:, i0 - k]
    for k in gate_ks:
        g[:, ig - k] += MIRROR_X * g[:, ig + k]
    for k in range(1, j0 + 1):
        g[j0 + k] += my * g[j0 - k]
    push = np.zeros(nx)               # the images' normal impulse per base column (grid.c 5.)
    if s["base"] == COULOMB:
        for k in range(1, min(j0, ny - 1 - j0) + 1):
            a, b = g[j0 - k], g[j0 + k]
            mg, mr = a[:, 0], b[:, 0] - a[:, 0]
            qg = a[:, 2] + dt * a[:, 4]
            qr = (b[:, 2] + a[:, 2]) + dt * (b[:, 4] + a[:, 4])
            ok = (b[:, 0] > 0) & (mg > 0)
            push += np.where(ok, (mr - mg) * (qr - qg) / np.where(ok, b[:, 0], 1.0) - (qr + qg), 0.0)
    X, Y = np.meshgrid(s["ox"] + h * np.arange(nx), s["oy"] + h * np.arange(ny), indexing="xy")
    m = g[..., 0]
    has = m > 0
    ms = np.where(has, m, 1.0)
    tol = 1e-9 * h
    on_mirror = X <= s["x_lo"] + tol   # its own mirror: no normal FLIP increment (grid.c 6.)
    vx0, vy0 = np.where(on_mirror, 0.0, g[..., 1] / ms), g[..., 2] / ms
    relax = 1.0 / (1.0 + dt * s["damping"])
    alpha = s.get("local_damping", 0.0)        # Cundall: f - alpha |f| sign(v_old)
    fx = g[..., 3] - alpha * np.abs(g[..., 3]) * np.sign(vx0)
    fy = g[..., 4] - alpha * np.abs(g[..., 4]) * np.sign(vy0)
    vx = (vx0 + dt * fx / ms) * relax
    vy = (vy0 + dt * fy / ms) * relax
    gate_y = s["gate_y0"] + s["gate_speed"] * t
    vx = np.where(on_mirror, 0.0, vx)
    vx = np.where((X >= s["x_hi"] - tol) & (vx > 0), 0.0, vx)
    vx = np.where((X >= s["gate_x"] - tol) & (Y >= gate_y - tol) & (vx > 0), 0.0, vx)
    vy = np.where((Y >= s["y_hi"] - tol) & (vy > 0), 0.0, vy)
    base = Y <= s["y_lo"] + tol
    if s["base"] == NO_SLIP:
        vx = np.where(base, 0.0, vx)
        vy = np.where(base, 0.0, vy)
    else:
        contact = base & (vy < 0)
        if s["base"] == COULOMB:
            normal = np.where(contact, -vy, 0.0) + push[None, :] / ms
            slip = np.abs(vx) - s["base_mu"] * np.maximum(normal, 0.0)
            vx = np.where(base, np.where(slip > 0, np.copysign(np.maximum(slip, 0), vx), 0.0), vx)
        vy = np.where(contact, 0.0, vy)
    out = np.stack([m, vx, vy, vx - vx0, vy - vy0], axis=-1)
    out[~has, 1:] = 0.0
    for k in range(1, i0 + 1):
        out[:, i0 - k] = MIRROR_X * out[:, i0 + k]
    for k in gate_ks:
        out[:, ig + k] = MIRROR_X * out[:, ig - k]
    for k in range(1, j0 + 1):
        out[j0 - k] = my * out[j0 + k]
    return out.reshape(-1, 5)


def lode_factor(dev, tau, sphi):
    """Twin of constitutive.h ``lode_factor``: the Mohr-Coulomb factor
    1 / (cos theta - sin theta sin(phi) / sqrt(3)) of each (xx, yy, xy, zz) deviator (tension
    positive), theta the Lode angle of -dev (+30 deg in triaxial compression); 1 where tau = 0."""
    j3 = -dev[:, 3] * (dev[:, 0] * dev[:, 1] - dev[:, 2] ** 2)
    safe = np.where(tau > 0, tau, 1.0)
    s3 = np.clip(1.5 * np.sqrt(3.0) * j3 / safe ** 3, -1.0, 1.0)
    theta = np.arcsin(s3) / 3.0
    return np.where(tau > 0, 1.0 / (np.cos(theta) - np.sin(theta) * sphi / np.sqrt(3.0)), 1.0)


def stress_update(stress, L, hoop_rate, rho, s, g=None):
    """Twin of ``_core.stress_update``: returns the updated (n,4) stress (docs/numerics.md);
    with the hysteretic mu(I) (``s["mu_start"]``) and its state ``g`` (n,), the pair
    (stress, new g) (constitutive.h 7.)."""
    dt, G, lam = s["dt"], s["G"], s["lam"]
    L = np.asarray(L, dtype=float)
    dxx, dyy, dxy, dzz = L[:, 0], L[:, 3], 0.5 * (L[:, 1] + L[:, 2]), hoop_rate
    w = 0.5 * (L[:, 1] - L[:, 2])
    trd = dxx + dyy + dzz
    sxx, syy, sxy, szz = stress.T
    t = np.stack([
        sxx + dt * (2 * w * sxy + 2 * G * dxx + lam * trd),
        syy + dt * (-2 * w * sxy + 2 * G * dyy + lam * trd),
        sxy + dt * (w * (syy - sxx) + 2 * G * dxy),
        szz + dt * (2 * G * dzz + lam * trd),
    ], axis=1)
    if s["model"] in (ELASTIC, NONLOCAL):
        return t
    p = -(t[:, 0] + t[:, 1] + t[:, 3]) / 3
    dev = t.copy()
    dev[:, [0, 1, 3]] += p[:, None]
    tau = np.sqrt(0.5 * (dev[:, 0] ** 2 + dev[:, 1] ** 2 + dev[:, 3] ** 2) + dev[:, 2] ** 2)
    scale = np.ones_like(p)
    pp = np.maximum(p, 0.0)
    lf = np.ones_like(p)
    if s.get("yield_shape", 0) == YIELD_SHAPE_MOHR_COULOMB:
        lf = lode_factor(dev, tau, s["mu_s"] if s["model"] == MU_I else s["mu_dp"])
    hyst = s["model"] == MU_I and "mu_start" in s and g is not None
    if s["model"] == MU_I and "dil_k" in s:
        return _dilatant_return(dev, tau, p, np.asarray(rho, dtype=float), lf, s)
    if s["model"] == MU_I:
        free = (rho < s["rho_c"]) | (p <= 0)
        S0, S2 = lf * s["mu_s"] * pp, lf * s["mu_2"] * pp
        Sy = S0
        if hyst:
            Sy = lf * np.where(np.asarray(g) == 0.0, s["mu_start"], s["mu_floor"]) * pp
        alpha = G * s["xi"] * dt * np.sqrt(pp)
        bq = alpha + S2 - tau
        B = 0.5 * (-bq + np.sqrt(np.maximum(bq * bq + 4 * alpha * (tau - S0), 0.0)))
        flow = (tau > Sy) & ~free
        tau_new = tau - B
        if hyst:
            tau_new = np.maximum(tau_new, lf * s["mu_floor"] * pp)
            safe = np.where(flow, tau_new, 1.0)
            g = np.where(free, -1.0, np.where(flow, (tau - tau_new) * pp / (G * dt * safe), 0.0))
        scale = np.where(flow, tau_new / np.where(tau > 0, tau, 1.0), 1.0)
    else:
        apex = -s["c_dp"] / s["mu_dp"] if s["mu_dp"] > 0 else 0.0
        free = p <= apex
        ymax = lf * (s["mu_dp"] * p + s["c_dp"])
        scale = np.where(tau > ymax, ymax / np.where(tau > 0, tau, 1.0), 1.0)
    out = scale[:, None] * dev
    out[:, [0, 1, 3]] -= p[:, None]
    out[free] = 0.0
    return (out, g) if hyst else out


def _dilatant_return(dev, tau, p, rho, lf, s):
    """Twin of constitutive.h 8. (the dilatant mu(I)), written from the scalar equation it
    solves, tau_tr - G dt gdot = lf p mu(I, phi) with I = I_0 gdot / (xi sqrt(p)), for I by
    bisection (not the kernel's quadratic roots), then the dilation's pressure and the cap."""
    dt, G, lam = s["dt"], s["G"], s["lam"]
    K, b, i0, xi = s["dil_k"], s["dil_b"], s["dil_i0"], s["xi"]
    contracts = bool(s["dil_contracts"])
    free = (rho < s["dil_rho_free"]) | (p <= 0)
    pp = np.where(free, 1.0, p)
    dphi = rho / s["dil_rho_s"] - s["dil_phi_c"]
    m0 = np.maximum(0.0, s["mu_s"] + K * dphi) if contracts else s["mu_s"] + K * np.maximum(dphi, 0.0)
    P = lf * pp
    flow = (tau > P * m0) & ~free
    a = G * xi * dt * np.sqrt(pp) / i0

    def excess(i_n):
        """K (phi - phi_eq(I)): the friction's and tan(psi)'s departure from mu(I)."""
        e = K * (dphi + b * i_n)
        return e if contracts else np.maximum(e, 0.0)

    def friction(i_n):
        base = s["mu_s"] + (s["mu_2"] - s["mu_s"]) * i_n / (i0 + i_n)
        if contracts:  # the kernel floors the I = 0 part, mu_s + K (phi - phi_c), at 0
            return m0 + (base - s["mu_s"]) + K * b * i_n
        return base + excess(i_n)

    lo, hi = np.zeros_like(p), np.where(flow, tau / np.maximum(a, 1e-300), 0.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        pos = tau - a * mid - P * friction(mid) > 0
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
    i_n = np.where(flow, 0.5 * (lo + hi), 0.0)
    gdot = i_n * xi * np.sqrt(pp) / i0
    pn = pp + (lam + 2.0 * G / 3.0) * dt * excess(i_n) * gdot
    tau_new = np.minimum(tau - a * i_n, lf * friction(i_n) * pn)
    scale = np.where(flow, tau_new / np.where(tau > 0, tau, 1.0), 1.0)
    out = scale[:, None] * dev
    out[:, [0, 1, 3]] -= np.where(flow, pn, pp)[:, None]
    out[free | (flow & (pn <= 0))] = 0.0
    return out


def linear_d(p_x, s):
    """Linear APIC's D_p per column of C (xx, xy, yx, yy): f (1 - f) h^2 along the column's
    axis, f the place in the cell, f (1 - f) floored at 1e-12 (twin of g2p.c ``linear_d``)."""
    g = (p_x - np.array([s["ox"], s["oy"]])) / s["h"]
    f = g - np.floor(g)
    d = np.maximum(f * (1.0 - f), 1e-12) * s["h"] ** 2
    return d[:, [0, 1, 0, 1]]


def g2p(particles, g_node, s):
    """Twin of ``_core.g2p``: returns the updated (x, v, stress, J, C) (status not modelled)."""
    x, v, st, mass, vol0, J, C = particles[:7]
    idx, N, grad, off = _stencil(x, s)
    gv, gdv = g_node[idx][..., 1:3], g_node[idx][..., 3:5]
    vpic = np.einsum("pk,pkd->pd", N, gv)
    dv = np.einsum("pk,pkd->pd", N, gdv)
    L = np.einsum("pka,pkb->pab", gv, grad).reshape(-1, 4)     # xx, xy, yx, yy
    dt, flip = s["dt"], s["flip"]
    hoop = vpic[:, 0] / x[:, 0] if s["geometry"] == AXISYM else np.zeros(len(x))
    B = np.einsum("pk,pka,pkb->pab", N, gv, off).reshape(-1, 4)
    x_new = x + dt * vpic
    if s["transfer"] == APIC:
        v_new = vpic
        if s["shape"] == QUADRATIC:
            C_new = 4.0 / s["h"] ** 2 * B
        else:                                   # B_p D_p^-1 at the moved position (g2p.c)
            C_new = B / linear_d(x_new, s)
    else:
        v_new = flip * (v + dv) + (1 - flip) * vpic
        C_new = C.copy()
    det = (1 + dt * L[:, 0]) * (1 + dt * L[:, 3]) - dt * dt * L[:, 1] * L[:, 2]
    J_new = J * det * (1 + dt * hoop)
    rho = mass / (J_new * vol0)
    return x_new, v_new, stress_update(st, L, hoop, rho, s), J_new, C_new


def g2p_deformation(particles, g_node, s):
    """Twin of the deformation gradient's update in ``_core.g2p`` (``deform_update`` in
    ``mpm/src/g2p.c``): F (n, 5) from the particle tuple's eighth entry and this grid's
    velocity gradient L (the one J takes): the in-plane part (xx, xy, yx, yy) becomes
    (I + dt L) F, the hoop / out-of-plane stretch F_tt becomes (1 + dt v_r / r) F_tt."""
    x, F = particles[0], particles[7]
    idx, N, grad, _ = _stencil(x, s)
    gv = g_node[idx][..., 1:3]
    vpic = np.einsum("pk,pkd->pd", N, gv)
    L = np.einsum("pka,pkb->pab", gv, grad)
    dt = s["dt"]
    hoop = vpic[:, 0] / x[:, 0] if s["geometry"] == AXISYM else np.zeros(len(x))
    out = np.empty_like(F)
    out[:, :4] = ((np.eye(2) + dt * L) @ F[:, :4].reshape(-1, 2, 2)).reshape(-1, 4)
    out[:, 4] = F[:, 4] * (1 + dt * hoop)
    return out


def _deformed(particles, g_node, s, update):
    """``(F_new,)`` when the tuple carries F (updated if ``update``), else ``()``."""
    if len(particles) < 8:
        return ()
    return (g2p_deformation(particles, g_node, s) if update else particles[7],)


def pressure_average(particles, s):
    """Twin of ``_core.pressure_average``: the stress with each particle's pressure replaced
    by the mass-weighted linear least-squares fit (its slope over the directions of spread
    > 1e-2 cell^2) over the particles of its cell that carry stress, given to them; for the
    frictional models a fitted p at or below the apex gives s = 0 and the deviator is capped
    at mu_2 p (mu(I)) or mu p + c (Drucker-Prager)."""
    x, v, st, mass, vol0, J, C = particles[:7]
    nx, ny, inv_h = s["nx"], s["ny"], 1.0 / s["h"]
    gx, gy = (x[:, 0] - s["ox"]) * inv_h, (x[:, 1] - s["oy"]) * inv_h
    i = np.clip(np.floor(gx).astype(np.int64), 0, nx - 2)
    j = np.clip(np.floor(gy).astype(np.int64), 0, ny - 2)
    xi, eta = gx - i - 0.5, gy - j - 0.5
    cell = j * nx + i
    p = -(st[:, 0] + st[:, 1] + st[:, 3]) / 3.0
    apex = -s["c_dp"] / s["mu_dp"] if s["model"] == DRUCKER_PRAGER and s["mu_dp"] > 0 else 0.0
    mu_i_like = s["model"] in (MU_I, NONLOCAL)          # the nonlocal model: mu(I)'s rules
    if mu_i_like:
        carries = mass >= s["rho_c"] * J * vol0
    elif s["model"] == DRUCKER_PRAGER:
        carries = p > apex
    else:
        carries = np.ones(len(x), bool)
    def total(w):
        return np.bincount(cell, np.where(carries, w, 0.0), nx * ny)[cell]
    m = np.where(carries, total(mass), 1.0)
    pc = total(mass * p) / m
    xc, yc = total(mass * xi) / m, total(mass * eta) / m
    Cm = np.empty((len(x), 2, 2))
    Cm[:, 0, 0] = total(mass * xi * xi) / m - xc * xc
    Cm[:, 0, 1] = Cm[:, 1, 0] = total(mass * xi * eta) / m - xc * yc
    Cm[:, 1, 1] = total(mass * eta * eta) / m - yc * yc
    r = np.stack([total(mass * p * xi) / m - pc * xc, total(mass * p * eta) / m - pc * yc], 1)
    lam, vec = np.linalg.eigh(Cm)                      # the pseudo-inverse over spreads > 1e-2
    inv = np.where(lam > 1e-2, 1.0 / np.where(lam > 1e-2, lam, 1.0), 0.0)
    b = np.einsum("pij,pj,pkj,pk->pi", vec, inv, vec, r)
    fit = pc + b[:, 0] * (xi - xc) + b[:, 1] * (eta - yc)
    out = st.copy()
    shift = np.where(carries, p - fit, 0.0)
    out[:, [0, 1, 3]] += shift[:, None]
    if s["model"] == ELASTIC:
        return out
    dev = out + fit[:, None] * np.array([1.0, 1.0, 0.0, 1.0])
    tau = np.sqrt(0.5 * (dev[:, 0] ** 2 + dev[:, 1] ** 2 + dev[:, 3] ** 2) + dev[:, 2] ** 2)
    cap = s["mu_2"] * fit if mu_i_like else s["mu_dp"] * fit + s["c_dp"]
    k = np.where(tau > cap, cap / np.where(tau > 0, tau, 1.0), 1.0)
    capped = k[:, None] * dev - fit[:, None] * np.array([1.0, 1.0, 0.0, 1.0])
    out = np.where((carries & (tau > cap))[:, None], capped, out)
    out[carries & (fit <= apex)] = 0.0
    return out


G2P_VELOCITY, G2P_MOVE, G2P_STRESS = 1, 2, 4
ORDER_USL, ORDER_MUSL, ORDER_USF = 0, 1, 2


def g2p_phase(particles, g_node, s, phase):
    """Twin of the split G2P passes of ``mpm/src/g2p.c`` (``mpm_g2p_phase``): the parts of
    :func:`g2p` that ``phase`` names (``G2P_VELOCITY``: v and C, ``G2P_MOVE``: x,
    ``G2P_STRESS``: J and stress; linear APIC: B_p after ``G2P_VELOCITY``, B_p D_p^-1 at
    the new position after ``G2P_MOVE``); returns the particle tuple with those parts new."""
    x, v, st, mass, vol0, J, C = particles[:7]
    x_new, v_new, st_new, J_new, C_new = g2p(particles, g_node, s)
    linear_apic = s["transfer"] == APIC and s["shape"] == LINEAR
    if phase & G2P_VELOCITY:     # linear APIC: B_p, divided by D_p(x new) in G2P_MOVE
        v, C = v_new, C_new * linear_d(x_new, s) if linear_apic else C_new
    if phase & G2P_MOVE:
        x = x_new
        if linear_apic:
            C = C / linear_d(x, s)
    if phase & G2P_STRESS:
        st, J = st_new, J_new
    return (x, v, st, mass, vol0, J, C) + _deformed(particles, g_node, s, phase & G2P_STRESS)


def step(particles, s, t=0.0):
    """Twin of one step of ``mpm_advance`` (``mpm/src/step.c``) in the order
    ``s["step_order"]`` (USL, MUSL, USF), without sorting and with the particle pressure;
    returns the new particle tuple.

    References
    ----------
    Sulsky, Chen & Schreyer (1994), Comput. Methods Appl. Mech. Eng. 118:179 (USL);
    Sulsky, Zhou & Schreyer (1995), Comput. Phys. Commun. 87:236 (MUSL);
    Bardenhagen (2002), J. Comput. Phys. 180:383 (USF).
    """
    order = s.get("step_order", ORDER_USL)
    still = dict(s, dt=0.0)         # grid_update with dt = 0: p / m and the walls only
    # the maps that only give the strain rate: linear APIC maps v_p alone (g2p.c header)
    flat = dict(s, transfer=FLIP) if s["shape"] == LINEAR else s
    if order == ORDER_USL and s["shape"] == LINEAR:
        # the linear spline's modified update (step.c): move with the updated grid, map the new
        # velocities back (walls, Coulomb as free-slip, no force, v_p alone), strain from that field
        g = grid_update(p2g(particles, s), s, t)
        particles = g2p_phase(particles, g, s, G2P_VELOCITY | G2P_MOVE)
        remap = dict(flat, dt=0.0, gravity=0.0, base=FREE_SLIP if s["base"] == COULOMB else s["base"])
        g = grid_update(p2g(particles, remap), remap, t)
        x, v, _, mass, vol0, _, C = particles[:7]
        _, _, st, J, _ = g2p(particles, g, s)
        return (x, v, st, mass, vol0, J, C) + _deformed(particles, g, s, True)
    if order == ORDER_USL:
        g = grid_update(p2g(particles, s), s, t)
        return g2p_phase(particles, g, s, G2P_VELOCITY | G2P_MOVE | G2P_STRESS)
    if order == ORDER_MUSL:
        g = grid_update(p2g(particles, s), s, t)
        particles = g2p_phase(particles, g, s, G2P_VELOCITY)
        g = grid_update(p2g(particles, flat), still, t)
        return g2p_phase(particles, g, s, G2P_MOVE | G2P_STRESS)
    if order == ORDER_USF:
        g = grid_update(p2g(particles, flat), still, t)
        particles = g2p_phase(particles, g, s, G2P_STRESS)
        g = grid_update(p2g(particles, s), s, t)
        return g2p_phase(particles, g, s, G2P_VELOCITY | G2P_MOVE)
    raise ValueError(f"step_order must be 0 (usl), 1 (musl) or 2 (usf), got {order!r}")


# ---- the nonlocal granular fluidity model (mpm/src/fluidity.h, fluidity.c) ---------------


def fluidity_local(stress, rho, s):
    """Twin of the local step (fluidity.h, steps 1-2) on trial stresses (n,4).

    Returns (stress, c, g_loc, dense): the stress with the stress-free particles zeroed
    (rho < rho_c or p <= 0), the coefficient c(mu) = |mu - mu_s| (mu_2 - mu_s) / (mu_2 - mu)
    and the local fluidity g_loc = gamma_dot_loc / mu of the implicit mu(I) return (0 where
    tau_tr <= mu_s p), and the mask of the particles that carry stress.

    References
    ----------
    Henann & Kamrin (2013), PNAS 110:6730; Dunatunga & Kamrin (2015), J. Fluid Mech. 779:483.
    """
    t = np.array(stress, dtype=float)
    dt, G = s["dt"], s["G"]
    p = -(t[:, 0] + t[:, 1] + t[:, 3]) / 3
    dense = ~((rho < s["rho_c"]) | (p <= 0))
    pp = np.where(dense, p, 1.0)
    dev = t.copy()
    dev[:, [0, 1, 3]] += p[:, None]
    tau = np.sqrt(0.5 * (dev[:, 0] ** 2 + dev[:, 1] ** 2 + dev[:, 3] ** 2) + dev[:, 2] ** 2)
    S0, S2 = s["mu_s"] * pp, s["mu_2"] * pp
    alpha = G * s["xi"] * dt * np.sqrt(pp)
    bq = alpha + S2 - tau
    B = 0.5 * (-bq + np.sqrt(np.maximum(bq * bq + 4 * alpha * (tau - S0), 0.0)))
    flow = tau > S0
    mu = np.where(flow, (tau - B) / pp, tau / pp)
    g_loc = np.where(flow, B / (G * dt * np.where(flow, mu, 1.0)), 0.0)
    c = np.abs(mu - s["mu_s"]) * (s["mu_2"] - s["mu_s"]) / (s["mu_2"] - mu)
    t[~dense] = 0.0
    return t, np.where(dense, c, 0.0), np.where(dense, g_loc, 0.0), dense


FLUIDITY_SEED = 1e-6     # fluidity.h: the dynamic form's floor on g_old, times g_loc


def fluidity_local_dynamic(stress, rho, g_old, s):
    """Twin of the dynamic form's local step (fluidity.h, ``fluidity_local_dynamic``):
    returns (stress, R, F, dense) per particle, written from the equation
    0 = A^2 d^2 lap(g) + (mu - mu_s) g - K g^2 linearised about g_old: where the local return
    flows, R = a g* / g_loc and F = a g* with a = max(mu_held, mu_loc) - mu_s, mu_held =
    tau_tr / (p + G dt g_old), g* = max(g_old, seed g_loc); elsewhere R = (mu_s - mu) +
    K(mu, p) g_old, F = 0, K = mu (mu_2 - mu) / (xi sqrt(p)).

    References
    ----------
    Henann & Kamrin (2014), Int. J. Plast. 60:145; Kamrin & Henann (2015), Soft Matter
    11:179.
    """
    t, _c, g_loc, dense = fluidity_local(stress, rho, s)
    st = np.asarray(stress, dtype=float)
    p = -(st[:, 0] + st[:, 1] + st[:, 3]) / 3
    pp = np.where(dense, p, 1.0)
    dev = st.copy()
    dev[:, [0, 1, 3]] += p[:, None]
    tau = np.sqrt(0.5 * (dev[:, 0] ** 2 + dev[:, 1] ** 2 + dev[:, 3] ** 2) + dev[:, 2] ** 2)
    flow = dense & (tau > s["mu_s"] * pp) & (g_loc > 0)
    gl = np.where(flow, g_loc, 1.0)
    mu_loc = tau / (pp + s["G"] * s["dt"] * g_loc)   # the local return: tau_loc = tau_tr - G dt g mu
    mu_held = tau / (pp + s["G"] * s["dt"] * g_old)
    a = np.maximum(mu_held, mu_loc) - s["mu_s"]
    gstar = np.maximum(g_old, FLUIDITY_SEED * gl)
    mu = tau / pp
    K = mu * (s["mu_2"] - mu) / (s["xi"] * np.sqrt(pp))
    R = np.where(flow, a * gstar / gl, (s["mu_s"] - mu) + K * g_old)
    F = np.where(flow, a * gstar, 0.0)
    still = dense & ~flow & (tau > s["mu_s"] * pp)    # a rounding above mu_s p: nothing flows
    R, F = np.where(still, 0.0, R), np.where(still, 0.0, F)
    return t, np.where(dense, R, 0.0), np.where(dense, F, 0.0), dense


def fluidity_return(stress, g, s):
    """Twin of the return with fluidity g (fluidity.h, step 4): the deviator of the trial
    stress scaled by p / (p + G dt g) at constant p, i.e. tau = tau_tr / (1 + G dt g / p)."""
    t = np.array(stress, dtype=float)
    p = -(t[:, 0] + t[:, 1] + t[:, 3]) / 3
    with np.errstate(invalid="ignore", divide="ignore"):      # p = 0: stress-free, masked by the caller
        scale = p / (p + s["G"] * s["dt"] * g)
    out = scale[:, None] * t
    out[:, [0, 1, 3]] += ((scale - 1.0) * p)[:, None]
    return out


def fluidity_matrix(V, R, nx, ny, k, h, j_zero=-1):
    """The nodal operator of fluidity.c as a scipy sparse matrix over the nodes with V > 0:
    sum_J w_IJ (g_I - g_J) + (R_I + 1e-15 V_I) g_I, w_IJ = k max(V_I, V_J) / h^2 over the
    four grid neighbours J with V_J > 0; the nodes of row ``j_zero`` (>= 0) are held at
    g = 0 and left out of the unknowns. Returns (A, active indices)."""
    import scipy.sparse as sp
    V = np.asarray(V, dtype=float).reshape(ny, nx)
    on = V > 0
    kh = k / (h * h)
    diag = np.where(on, np.asarray(R, dtype=float).reshape(ny, nx) + 1e-15 * V, 0.0)
    rows, cols, vals = [], [], []
    index = np.arange(nx * ny).reshape(ny, nx)
    for (di, dj) in ((1, 0), (0, 1)):
        a = (slice(0, ny - dj), slice(0, nx - di))
        b = (slice(dj, ny), slice(di, nx))
        link = on[a] & on[b]
        w = np.where(link, kh * np.maximum(V[a], V[b]), 0.0)
        diag[a] += w
        diag[b] += w
        i, j = index[a][link], index[b][link]
        rows += [i, j]
        cols += [j, i]
        vals += [-w[link], -w[link]]
    unknown = on.copy()
    if 0 <= j_zero < ny:
        unknown[j_zero] = False
    act = index[unknown]
    n = nx * ny
    A = sp.coo_matrix((np.concatenate(vals + [diag.ravel()[act]]),
                       (np.concatenate(rows + [act]), np.concatenate(cols + [act]))), shape=(n, n))
    A = A.tocsr()[act][:, act]
    return A, act


def fluidity_solve(V, R, F, nx, ny, k, h, j_zero=-1):
    """Twin of ``_core.fluidity_solve``: the exact (sparse direct) solution of the nodal
    system, (nx ny,) with 0 off the active nodes and on row ``j_zero``."""
    import scipy.sparse.linalg as spla
    A, act = fluidity_matrix(V, R, nx, ny, k, h, j_zero)
    g = np.zeros(nx * ny)
    if act.size:
        g[act] = spla.spsolve(A.tocsc(), np.asarray(F, dtype=float)[act])
    return g


def fluidity_update(particles, s, g_old=None):
    """Twin of ``_core.fluidity_update`` with the nodal system solved exactly: returns
    (stress, p_g) from particles (x, v, stress, mass, vol0, J) holding trial stresses.
    With ``s["nl_form"]`` dynamic, ``g_old`` is the particles' fluidity of the last step and
    a no-slip base (``s["base"]``) holds its node row at g = 0."""
    x, _v, st, mass, vol0, J = particles[:6]
    rho = mass / (J * vol0)
    j_zero = -1
    if s.get("nl_form", _core.NL_FORM_STEADY) == _core.NL_FORM_DYNAMIC:
        t, r_p, f_p, dense = fluidity_local_dynamic(st, rho, g_old, s)
        if s.get("base") == _core.BASE_NO_SLIP:
            j_zero = int(round((s["y_lo"] - s["oy"]) / s["h"]))
    else:                                             # the steady form: R = c, F = c g_loc
        t, r_p, g_loc, dense = fluidity_local(st, rho, s)
        f_p = r_p * g_loc
    idx, N, _grad, _off = _stencil(x, s)
    n_nodes = s["nx"] * s["ny"]
    Vp = J * vol0
    d = dense[:, None]
    V = np.bincount(idx.ravel(), (np.where(d, N * Vp[:, None], 0.0)).ravel(), n_nodes)
    R = np.bincount(idx.ravel(), (np.where(d, N * (Vp * r_p)[:, None], 0.0)).ravel(), n_nodes)
    F = np.bincount(idx.ravel(), (np.where(d, N * (Vp * f_p)[:, None], 0.0)).ravel(), n_nodes)
    g_node = fluidity_solve(V, R, F, s["nx"], s["ny"], s["nl_k"], s["h"], j_zero)
    p_g = np.where(dense, np.maximum((N * g_node[idx]).sum(axis=1), 0.0), 0.0)
    out = np.where(d, fluidity_return(t, p_g, s), 0.0)
    return out, p_g


# ---- CPDI1 (mpm/src/shape.h; Sadeghirad, Brannon & Burghardt 2011) ------------------------
# Written from the boundary integral rather than from shape.h's corner vectors: the domain
# is the parallelogram x_p + F [-l, l]^2, N_I is replaced on it by its interpolation from
# the corner values, so S_Ip = 1/4 sum_c N_I(x_c) and grad S_Ip = (1 / A) sum over the edges
# of (N_a + N_b) / 2 times the edge's outward normal times its length (here each corner's
# share: the half-sum of the normals of its two edges, over A).

CPDI = _core.SHAPE_CPDI
CPDI_SIGNS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])  # counter-clockwise


def cpdi_domain_F(F, aspect):
    """The bounded domain gradients (n,2,2) of F (n,2,2) (shape.h's cpdi_domain), written from
    numpy's singular value decomposition F = W diag(l1, l2) V^T rather than the closed form:
    where l1 > aspect l2 (and det F > 0) the stretches become sqrt(J aspect), sqrt(J / aspect)
    on the same singular vectors, J = det F; elsewhere F itself."""
    W, sv, Vt = np.linalg.svd(F)
    det = np.linalg.det(F)
    with np.errstate(invalid="ignore", divide="ignore"):
        act = (det > 0) & (sv[:, 0] > aspect * sv[:, 1])
        f = np.stack([np.sqrt(det * aspect), np.sqrt(det / aspect)], axis=-1)
    bounded = np.einsum("pab,pb,pbc->pac", W, np.where(act[:, None], f, 0.0), Vt)
    return np.where(act[:, None, None], bounded, F)


def cpdi_corners(p_x, p_F, s):
    """Corners (n,4,2) [m] of the particle domains x_p + Fd [-l, l]^2, l = ``s["lp"]``, Fd the
    bounded gradient (:func:`cpdi_domain_F`, bound ``s["cpdi_aspect"]``), and each corner's
    gradient vector g_c (n,4,2) [1/m] from the edges' outward normals."""
    F = cpdi_domain_F(p_F[:, :4].reshape(-1, 2, 2), s["cpdi_aspect"])
    rel = s["lp"] * np.einsum("pab,cb->pca", F, CPDI_SIGNS)   # corners - x_p
    corners = p_x[:, None, :] + rel
    edge = np.roll(rel, -1, axis=1) - rel                      # edge c: corner c -> c + 1
    normal = np.stack([edge[..., 1], -edge[..., 0]], axis=-1)  # outward, times its length
    area = 0.5 * np.sum(rel[..., 0] * np.roll(rel[..., 1], -1, axis=1)   # the shoelace
                        - np.roll(rel[..., 0], -1, axis=1) * rel[..., 1], axis=1)
    inv_a = np.where(area > 0, 1.0 / np.where(area > 0, area, 1.0), 0.0)
    g = 0.5 * (normal + np.roll(normal, 1, axis=1)) * inv_a[:, None, None]
    return corners, g


def cpdi_corner_factors_axisym(p_x, p_F, s):
    """r-z: each corner's factor wc (n,4) of the r-weighted weight and its gradient vector
    G (n,4,2) [1/m], S_Ip = sum_c N_I(x_c) wc_c, grad S_Ip = sum_c N_I(x_c) G_c, written from
    the volume integrals (1 / A r_p) int Q_c r dA and (1 / A r_p) int grad Q_c r dA over the
    parallelogram, Q_c its bilinear corner function, by 2 x 2 Gauss points on the reference
    square (exact: the integrands are at most quadratic in each reference coordinate), not
    from shape.h's edge sums. A = 4 det [r1 r2], r = the radius of the point.

    References
    ----------
    Nairn & Guilkey (2015), Int. J. Numer. Meth. Eng. 101:127 (axisymmetric GIMP and CPDI).
    """
    F = cpdi_domain_F(p_F[:, :4].reshape(-1, 2, 2), s["cpdi_aspect"])
    jac = s["lp"] * F                                           # x = x_p + jac (xi, eta)
    det = np.linalg.det(jac)
    inv_t = np.linalg.inv(np.where((det > 0)[:, None, None], jac, np.eye(2))).transpose(0, 2, 1)
    gp = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    n = len(p_x)
    wc = np.zeros((n, 4))
    G = np.zeros((n, 4, 2))
    for xi in gp:
        for eta in gp:                                          # Gauss weights 1 each
            r = p_x[:, 0] + jac[:, 0, 0] * xi + jac[:, 0, 1] * eta
            for c, (sx, sy) in enumerate(CPDI_SIGNS):
                q = 0.25 * (1 + sx * xi) * (1 + sy * eta)
                dq = np.array([0.25 * sx * (1 + sy * eta), 0.25 * sy * (1 + sx * xi)])
                wc[:, c] += q * r
                G[:, c] += np.einsum("pab,b->pa", inv_t, dq) * r[:, None]
    # sum over the 4 Gauss points of f = (4 / A) int f dA: divide by 4 r_p
    wc /= 4 * p_x[:, 0, None]
    G /= 4 * p_x[:, 0, None, None]
    G[det <= 0] = 0.0
    G[det <= 0, :, 0] = -0.25 / p_x[det <= 0, 0, None]          # shape.h's 1 / A = 0
    return wc, G


def _cpdi_hats(p_x, p_F, s):
    """Node (n,16) flat indices and hat values N_I(x_c) (n,16) of the corners' 2 x 2 cells;
    entry 4 c + 2 b + a is node (i_c + a, j_c + b) of corner c's cell (i_c, j_c)."""
    corners, _ = cpdi_corners(p_x, p_F, s)
    gx = (corners[..., 0] - s["ox"]) / s["h"]
    gy = (corners[..., 1] - s["oy"]) / s["h"]
    bx = np.clip(np.floor(gx), 0, s["nx"] - 2)
    by = np.clip(np.floor(gy), 0, s["ny"] - 2)
    fx, fy = gx - bx, gy - by
    n = len(p_x)
    node = np.empty((n, 16), dtype=np.intp)
    hat = np.empty((n, 16))
    for c in range(4):
        for b in range(2):
            for a in range(2):
                e = 4 * c + 2 * b + a
                hat[:, e] = (fx[:, c] if a else 1 - fx[:, c]) * (fy[:, c] if b else 1 - fy[:, c])
                node[:, e] = (by[:, c].astype(np.intp) + b) * s["nx"] + bx[:, c].astype(np.intp) + a
    return node, hat


def cpdi_weights(p_x, p_F, s):
    """Twin of ``_core.cpdi_weights``: node (n,16) flat indices, w (n,16) the shares
    N_I(x_c) wc_c of S_Ip (wc = 1/4 in plane strain; r-z: :func:`cpdi_corner_factors_axisym`),
    dw (n,16,2) the shares N_I(x_c) g_c of grad S_Ip [1/m]; entry 4 c + 2 b + a is node
    (i_c + a, j_c + b) of corner c's cell (i_c, j_c)."""
    node, hat = _cpdi_hats(p_x, p_F, s)
    if s["geometry"] == AXISYM:
        wc, g = cpdi_corner_factors_axisym(p_x, p_F, s)
    else:
        _, g = cpdi_corners(p_x, p_F, s)
        wc = np.full((len(p_x), 4), 0.25)
    corner = np.arange(16) // 4
    return node, hat * wc[:, corner], hat[..., None] * g[:, corner]


def cpdi_p2g(particles, s):
    """Twin of ``_core.p2g`` under CPDI1 (FLIP): g_node (nx*ny, 5) = m S, m S v,
    -V sigma . grad S - S m g e_y summed over the particles, node by node; in r-z S and
    grad S r-weighted and the radial force with the hoop term -V sigma_tt Sbar / r_p,
    Sbar = 1/4 sum_c N_I(x_c) the plain average."""
    x, v, st, mass, vol0, J, C, F = particles[:8]
    idx, N, grad = cpdi_weights(x, F, s)
    vol = J * vol0
    fx = -vol[:, None] * (st[:, 0, None] * grad[..., 0] + st[:, 2, None] * grad[..., 1])
    if s["geometry"] == AXISYM:
        fx = fx - (vol * st[:, 3] / x[:, 0])[:, None] * 0.25 * _cpdi_hats(x, F, s)[1]
    fy = -vol[:, None] * (st[:, 2, None] * grad[..., 0] + st[:, 1, None] * grad[..., 1]) \
        - (mass * s["gravity"])[:, None] * N
    g = np.zeros((s["nx"] * s["ny"], 5))
    for col, val in enumerate([mass[:, None] * N, mass[:, None] * N * v[:, None, 0],
                               mass[:, None] * N * v[:, None, 1], fx, fy]):
        np.add.at(g[:, col], idx.ravel(), val.ravel())
    return g


def cpdi_g2p(particles, g_node, s):
    """Twin of ``_core.g2p`` under CPDI1 (FLIP): the updated (x, v, stress, J, F),
    with v_pic = sum S v_I, L = sum v_I (x) grad S, F <- (I + dt L) F and, in r-z, the hoop
    rate v_r / r_p from the plain average v_r = sum Sbar v_r,I (F_tt and J with it)."""
    x, v, st, mass, vol0, J, C, F = particles[:8]
    idx, N, grad = cpdi_weights(x, F, s)
    gv, gdv = g_node[idx][..., 1:3], g_node[idx][..., 3:5]
    vpic = np.einsum("pk,pkd->pd", N, gv)
    dv = np.einsum("pk,pkd->pd", N, gdv)
    L = np.einsum("pka,pkb->pab", gv, grad)
    hoop = np.zeros(len(x))
    if s["geometry"] == AXISYM:
        hoop = np.einsum("pk,pk->p", 0.25 * _cpdi_hats(x, F, s)[1], gv[..., 0]) / x[:, 0]
    dt, flip = s["dt"], s["flip"]
    x_new = x + dt * vpic
    v_new = flip * (v + dv) + (1 - flip) * vpic
    det = np.linalg.det(np.eye(2) + dt * L)
    J_new = J * det * (1 + dt * hoop)
    F_new = F.copy()
    F_new[:, :4] = ((np.eye(2) + dt * L) @ F[:, :4].reshape(-1, 2, 2)).reshape(-1, 4)
    F_new[:, 4] = F[:, 4] * (1 + dt * hoop)
    rho = mass / (J_new * vol0)
    return x_new, v_new, stress_update(st, L.reshape(-1, 4), hoop, rho, s), J_new, F_new


def cpdi_step(particles, s, t=0.0):
    """Twin of one CPDI1 step of ``mpm_advance`` (``mpm/src/step.c``) in the order
    ``s["step_order"]``, without sorting and with the particle pressure: USL with the linear
    spline's modified update (move with the updated grid, map the new velocities back with
    the walls, Coulomb as free-slip, no force; J, F and the stress from that field), MUSL,
    USF; returns the new particle tuple (x, v, stress, mass, vol0, J, C, F).

    References
    ----------
    Sadeghirad, Brannon & Burghardt (2011), Int. J. Numer. Meth. Eng. 86:1435 (CPDI);
    Sulsky, Zhou & Schreyer (1995), Comput. Phys. Commun. 87:236 (the modified update).
    """
    order = s.get("step_order", ORDER_USL)
    still = dict(s, dt=0.0)

    def update(parts, g, phase):
        x, v, st, mass, vol0, J, C, F = parts[:8]
        x_new, v_new, st_new, J_new, F_new = cpdi_g2p(parts, g, s)
        if phase & G2P_VELOCITY:
            v = v_new
        if phase & G2P_MOVE:
            x = x_new
        if phase & G2P_STRESS:
            st, J, F = st_new, J_new, F_new
        return (x, v, st, mass, vol0, J, C, F)

    if order == ORDER_USL:
        g = grid_update(cpdi_p2g(particles, s), s, t)
        particles = update(particles, g, G2P_VELOCITY | G2P_MOVE)
        remap = dict(s, dt=0.0, gravity=0.0, base=FREE_SLIP if s["base"] == COULOMB else s["base"])
        g = grid_update(cpdi_p2g(particles, remap), remap, t)
        return update(particles, g, G2P_STRESS)
    if order == ORDER_MUSL:
        g = grid_update(cpdi_p2g(particles, s), s, t)
        particles = update(particles, g, G2P_VELOCITY)
        g = grid_update(cpdi_p2g(particles, s), still, t)
        return update(particles, g, G2P_MOVE | G2P_STRESS)
    if order == ORDER_USF:
        g = grid_update(cpdi_p2g(particles, s), still, t)
        particles = update(particles, g, G2P_STRESS)
        g = grid_update(cpdi_p2g(particles, s), s, t)
        return update(particles, g, G2P_VELOCITY | G2P_MOVE)
    raise ValueError(f"step_order must be 0 (usl), 1 (musl) or 2 (usf), got {order!r}")
