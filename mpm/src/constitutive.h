/*
 * constitutive.h -- stress update of one particle (docs/numerics.md), inlined into g2p.c
 * (constitutive.c holds the callable copy for the tests).
 *
 * Stress components s = (xx, yy, xy, zz); zz is the out-of-plane stress (plane strain,
 * D_zz = 0) or the hoop stress (axisymmetric, D_zz = v_r / r). Tension is positive and
 * p = -tr(s) / 3 over all three normal components.
 *
 * 1. Jaumann trial: s_tr = s + dt (W s - s W + 2 G D + lambda tr(D) I).
 * 2. elastic: s = s_tr.
 * 3. mu(I) (Dunatunga & Kamrin 2015, J. Fluid Mech. 779:483): rho < rho_c or p_tr <= 0 gives
 *    s = 0 (disconnected; never a sqrt of a negative p). With s0 = dev s_tr and
 *    tau_tr = sqrt(s0:s0 / 2): tau_tr <= mu_s p is elastic; otherwise the implicit update
 *    tau = tau_tr - G dt gdot, tau = p (mu_s + (mu_2 - mu_s) / (xi sqrt(p) / gdot + 1))
 *    has the closed-form root B = tau_tr - tau (S0 = mu_s p, S2 = mu_2 p,
 *    alpha = G xi dt sqrt(p)):
 *      B = [-(alpha + S2 - tau_tr) + sqrt((alpha + S2 - tau_tr)^2 + 4 alpha (tau_tr - S0))] / 2
 *    and s = (tau / tau_tr) s0 - p I.
 * 5. nonlocal granular fluidity (MODEL_NONLOCAL): s = s_tr here; the stress-free rule, the
 *    local return, the grid solve for the fluidity and the return with it follow once every
 *    particle has its trial stress (fluidity.h, fluidity.c, called from step.c).
 * 4. Drucker-Prager, non-associated with zero dilatancy: tau <= mu p + c, the deviator
 *    scaled back onto the cone at constant p; stress-free at or beyond the apex.
 * 6. Yield shape (mu(I) and Drucker-Prager): YIELD_SHAPE_CIRCLE is the cone above, the same
 *    tau / p on every stress path (the tensorial mu(I) of Jop, Forterre & Pouliquen 2006).
 *    YIELD_SHAPE_MOHR_COULOMB multiplies mu_s, mu_2 (and mu, c) by lode_factor(theta), the
 *    Mohr-Coulomb section through the simple-shear value: with sin(phi) = mu_s (the friction
 *    measured in simple shear, where tau / p = sin phi for Mohr-Coulomb), the factor is
 *    1 / (cos theta - sin theta sin(phi) / sqrt(3)) (Lode angle theta in [-30, 30] deg,
 *    +30 triaxial compression, 0 shear, -30 extension): 1 in shear, 1.39 in triaxial
 *    compression at mu_s = 0.50 (where the circle is 28 % weaker than Mohr-Coulomb). The
 *    return stays radial at constant p, which keeps theta, so the factor of the trial stress
 *    is that of the returned one (Potts & Zdravkovic 1999, ch. 7; docs/numerics.md).
 * 7. Hysteretic mu(I) (m->hysteretic, with the particle's state g): the friction a settled
 *    packing must exceed to start is mu_start, above the friction mu_floor >= mu_s below which
 *    a flowing one stops (Pouliquen 1999's theta_start and theta_stop; the law of Edwards,
 *    Russell, Johnson & Gray 2019, J. Fluid Mech. 875:1058, with its intermediate branch
 *    flat: mu = mu_start at I = 0 and max(mu(I), mu_floor) at any I > 0). A particle at rest
 *    (g = 0) is elastic while tau_tr <= mu_start p; a moving one (g != 0) while
 *    tau_tr <= mu_floor p, and an elastic step leaves it at rest. A flowing step returns to
 *    tau = max(tau_mu(I), mu_floor p), the unique root of tau = tau_tr - G dt gdot with the
 *    floored law (nondecreasing in gdot), and stores g = gdot / mu (mu = tau / p, the local
 *    fluidity). A stress-free particle stores g = -1: it is moving, not at rest, when it
 *    reconnects.
 * 8. Dilatant mu(I) (m->dilatant; Roux & Radjai 1998, Pailha & Pouliquen 2009, J. Fluid
 *    Mech. 633:115): with phi = rho / rho_s and the steady volume fraction
 *    phi_eq(I) = phi_c - b I, the friction is mu(I) + K (phi - phi_eq(I)) and the plastic
 *    flow dilates at tr(D_p) = tan(psi) gdot, tan(psi) = K (phi - phi_eq(I)): a packing denser
 *    than its steady state is stronger and dilates, a looser one is weaker and compacts, and
 *    at phi = phi_eq(I) it is the local mu(I). Writing m0 = max(0, mu_s + K (phi - phi_c))
 *    and kb = K b, the friction is m0 + (mu_2 - mu_s) I / (I_0 + I) + kb I; at the trial
 *    pressure the implicit update tau = tau_tr - G dt gdot, I = I_0 gdot / (xi sqrt(p)),
 *    is the positive root of the quadratic
 *      (a + P kb) I^2 - qb I - (tau_tr - P m0) I_0 = 0,
 *      qb = tau_tr - a I_0 - P (m0 + mu_2 - mu_s + kb I_0),
 *    (a = G xi dt sqrt(p) / I_0, P = lf p), unique because the left side of
 *    tau_tr - a I = P mu(I) falls and the right side rises. The plastic dilation then moves
 *    the pressure by the elastic response to it, p = p_tr + K_bulk dt tan(psi) gdot
 *    (K_bulk = lambda + 2 G / 3), and tau = min(tau_tr - a I, lf mu p): the return is
 *    first-order accurate in dt in the volumetric part. The stress-free density is
 *    dil_rho_free, not rho_c: a dilatant packing flows connected below phi_c. With
 *    dil_state, phi is instead the particle's state g, a memory of the packing: the
 *    pressure is not moved and the continuum stays isochoric, stress-free below rho_c (as
 *    in 3.), while g relaxes as the dilation would move the density,
 *    g <- g (1 - dt tan(psi) gdot).
 * 9. Layer-depth friction (m->depth_friction, the plain mu(I) only): mu_s and mu_2 are both
 *    raised by dmu = df_rise exp(-h / df_len), h the depth of the material at the particle
 *    (depth.c), so that a layer of depth h stops at Pouliquen (1999)'s tan theta_stop(h)
 *    = mu_s + df_rise exp(-h / (L d)). With df_floor the law is instead max(mu(I),
 *    mu_s + dmu): the stopping friction of the layer floors the flowing one (Pouliquen &
 *    Forterre 2002's static branch below their dynamic one). The caller passes dmu (0
 *    without it).
 */
#ifndef MPM_CONSTITUTIVE_H
#define MPM_CONSTITUTIVE_H

#include <math.h>
#include "mpm.h"

/* the pressure at the apex of the frictional models' yield surface: stress-free at or below
 * it (0 for mu(I), -c / mu for Drucker-Prager) */
static inline double apex_pressure(const mpm_material *m)
{
    return m->model == MODEL_DRUCKER_PRAGER && m->mu_dp > 0.0 ? -m->c_dp / m->mu_dp : 0.0;
}

/* The Mohr-Coulomb factor of a deviator d = (xx, yy, xy, zz) (tension positive) with
 * J2 = tau2 > 0, for sin(phi) = sphi < 1: 1 / (cos theta - sin theta sphi / sqrt(3)), theta
 * the Lode angle of the compression-positive deviator -d, sin 3 theta =
 * (3 sqrt(3) / 2) J3(-d) / J2^(3/2), J3(-d) = -det d = -d_zz (d_xx d_yy - d_xy^2). */
static inline double lode_factor(double d0, double d1, double dxy, double d3, double tau2,
                                 double sphi)
{
    const double j3 = -d3 * (d0 * d1 - dxy * dxy);
    double s3 = 2.598076211353316 * j3 / (tau2 * sqrt(tau2));
    s3 = s3 > 1.0 ? 1.0 : (s3 < -1.0 ? -1.0 : s3);
    const double theta = asin(s3) * (1.0 / 3.0);
    return 1.0 / (cos(theta) - sin(theta) * sphi * 0.5773502691896258);
}

/* 8.: the positive root I of (a + P kb) I^2 - qb I - (tau_tr - P m0) I_0 = 0, the implicit
 * update tau_tr - a I = P (m0 + dmu I / (I_0 + I) + kb I) (tau_tr > P m0) */
static inline double dilatant_root(double tau_tr, double a, double P, double m0, double dmu,
                                   double kb, double i0)
{
    const double qa = a + P * kb;
    const double qb = tau_tr - a * i0 - P * (m0 + dmu + kb * i0);
    const double qc = (tau_tr - P * m0) * i0;
    const double sq = sqrt(qb * qb + 4.0 * qa * qc);
    return qb >= 0.0 ? (qb + sq) / (2.0 * qa) : 2.0 * qc / (sq - qb);
}

/* 8.: the dilatant mu(I)'s return of a trial stress (deviator d0, d1, dxy, d3 with
 * J2 = tau2, pressure p > 0, sp = sqrt(p), Lode factor lf) into s */
static inline void dilatant_return(const mpm_material *m, double s[4], double d0, double d1,
                                   double dxy, double d3, double tau2, double p, double sp,
                                   double lf, double rho, double dt, double *g)
{
    const int state = m->dil_state && g != NULL;
    const double phi = state ? *g : rho / m->dil_rho_s;
    const double dphi = phi - m->dil_phi_c;
    const double K = m->dil_k, dmu = m->mu_2 - m->mu_s;
    /* the friction at I = 0: both sides K (phi - phi_c), floored at -mu_s; dense side only,
     * K (phi - phi_c)_+ */
    const double m0 =
        m->dil_contracts ? fmax(0.0, m->mu_s + K * dphi) : m->mu_s + K * fmax(0.0, dphi);
    const double P = lf * p;
    double scale = 1.0, pn = p;
    if (tau2 > P * m0 * P * m0) {
        const double tau_tr = sqrt(tau2);
        const double i0 = m->dil_i0, kb = K * m->dil_b;
        const double a = m->G * m->xi * dt * sp / i0;
        double I, tan_psi, mu;
        if (!m->dil_contracts && dphi < 0.0) {
            /* looser than phi_c: the plain mu(I) up to I* = -dphi / b, where the packing
             * is at its steady density, and dilatant beyond */
            I = dilatant_root(tau_tr, a, P, m->mu_s, dmu, 0.0, i0);
            tan_psi = 0.0;
            mu = m->mu_s + dmu * I / (i0 + I);
            if (kb > 0.0 && I * m->dil_b > -dphi) {
                I = dilatant_root(tau_tr, a, P, m->mu_s + K * dphi, dmu, kb, i0);
                tan_psi = K * (dphi + m->dil_b * I);
                mu = m->mu_s + dmu * I / (i0 + I) + tan_psi;
            }
        } else {
            I = dilatant_root(tau_tr, a, P, m0, dmu, kb, i0);
            tan_psi = K * (dphi + m->dil_b * I);
            mu = m0 + dmu * I / (i0 + I) + kb * I;
        }
        const double gdot = I * m->xi * sp / i0;
        if (state) /* the packing relaxes as the dilation would move it: dphi = -phi tr(D_p) dt */
            *g = phi * (1.0 - dt * tan_psi * gdot);
        else
            pn = p + (m->lam + (2.0 / 3.0) * m->G) * dt * tan_psi * gdot;
        if (pn <= 0.0) {
            s[0] = s[1] = s[2] = s[3] = 0.0;
            return;
        }
        scale = fmin(tau_tr - a * I, lf * mu * pn) / tau_tr;
    }
    s[0] = scale * d0 - pn;
    s[1] = scale * d1 - pn;
    s[2] = scale * dxy;
    s[3] = scale * d3 - pn;
}

MPM_HOT void stress_update_inline(const mpm_material *m, double s[4], const double L[4],
                                  double hoop_rate, double rho, double dt, double *g, double dmu)
{
    const double dxx = L[0], dyy = L[3], dxy = 0.5 * (L[1] + L[2]), dzz = hoop_rate;
    const double w = 0.5 * (L[1] - L[2]); /* W_xy */
    const double trd = dxx + dyy + dzz;
    const double G2 = 2.0 * m->G, lt = m->lam * trd;
    const double sxx = s[0], syy = s[1], sxy = s[2], szz = s[3];
    double t[4];
    t[0] = sxx + dt * (2.0 * w * sxy + G2 * dxx + lt);
    t[1] = syy + dt * (-2.0 * w * sxy + G2 * dyy + lt);
    t[2] = sxy + dt * (w * (syy - sxx) + G2 * dxy);
    t[3] = szz + dt * (G2 * dzz + lt);
    /* MODEL_NONLOCAL: the trial stress only; fluidity.c returns it after the grid solve */
    if (m->model == MODEL_ELASTIC || m->model == MODEL_NONLOCAL) {
        s[0] = t[0];
        s[1] = t[1];
        s[2] = t[2];
        s[3] = t[3];
        return;
    }
    const double p = -(t[0] + t[1] + t[3]) * (1.0 / 3.0);
    const double apex = apex_pressure(m);
    const int hyst = m->hysteretic && g != NULL; /* hysteretic: set for MODEL_MU_I only */
    const double rho_free = m->dilatant && !m->dil_state ? m->dil_rho_free : m->rho_c;
    if ((m->model == MODEL_MU_I && rho < rho_free) || p <= apex) {
        s[0] = s[1] = s[2] = s[3] = 0.0;
        if (hyst) *g = -1.0; /* 7.: moving, not at rest */
        return;
    }
    /* The yield tests compare squares, and sqrt(p) is started before tau_tr is known: the
     * two square roots then run side by side instead of one after the other (the return
     * map's dependent sqrt / sqrt / divide chain was the largest stall of the step). */
    const double sp = m->model == MODEL_MU_I ? sqrt(p) : 0.0; /* p > 0 here for mu(I) */
    const double d0 = t[0] + p, d1 = t[1] + p, d3 = t[3] + p;
    const double tau2 = 0.5 * (d0 * d0 + d1 * d1 + d3 * d3) + t[2] * t[2];
    double scale = 1.0;
    const double lf =
        m->yield_shape == YIELD_SHAPE_MOHR_COULOMB && tau2 > 0.0
            ? lode_factor(d0, d1, t[2], d3, tau2, m->model == MODEL_MU_I ? m->mu_s : m->mu_dp)
            : 1.0;
    if (m->model == MODEL_MU_I && m->dilatant) {
        dilatant_return(m, s, d0, d1, t[2], d3, tau2, p, sp, lf, rho, dt, g);
        return;
    }
    if (m->model == MODEL_MU_I) {
        /* 9.: the layer-depth friction raises mu_s and mu_2 alike, or (df_floor) floors
         * the friction at mu_s + dmu (dmu = 0 without it) */
        const double shift = m->df_floor ? 0.0 : dmu;
        const double S0 = lf * (m->mu_s + shift) * p, Sd = lf * (m->mu_s + dmu) * p;
        /* 7.: the yield friction of a particle at rest or moving (mu_s without hysteresis) */
        const double Sy = hyst ? lf * (*g == 0.0 ? m->mu_start : m->mu_floor) * p : Sd;
        if (tau2 > Sy * Sy) {
            const double tau_tr = sqrt(tau2);
            const double S2 = lf * (m->mu_2 + shift) * p;
            const double alpha = m->G * m->xi * dt * sp;
            const double bq = alpha + S2 - tau_tr;
            const double B = 0.5 * (-bq + sqrt(bq * bq + 4.0 * alpha * (tau_tr - S0)));
            double tau = tau_tr - B;
            if (m->df_floor && tau < Sd) tau = Sd; /* 9.: the floor */
            if (hyst) {
                const double Sf = lf * m->mu_floor * p;
                if (tau < Sf) tau = Sf;
                *g = (tau_tr - tau) * p / (m->G * dt * tau);
            }
            scale = tau / tau_tr;
        } else if (hyst) {
            *g = 0.0; /* an elastic step: at rest */
        }
    } else {
        const double ymax = lf * (m->mu_dp * p + m->c_dp);
        if (tau2 > ymax * ymax) scale = ymax / sqrt(tau2);
    }
    s[0] = scale * d0 - p;
    s[1] = scale * d1 - p;
    s[2] = scale * t[2];
    s[3] = scale * d3 - p;
}

#endif
