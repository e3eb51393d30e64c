/*
 * shape.h -- 1D shape functions, inlined into the hot loops.
 *
 * xg is a position in grid units, (x - ox) / h. Fills the first node index and the
 * weights w[k], derivatives dw[k] (per unit grid length: multiply by 1/h) of the nodes
 * base .. base + support - 1. Returns the support (2 linear, 3 quadratic B-spline and uGIMP).
 *
 * uGIMP (Bardenhagen & Kober 2004, eq. 40, the "uniform" GIMP): the particle is a square of
 * half-width l_p (fixed: half the initial particle spacing), and its weight at node I is the
 * average of the linear hat N_I over that square, S_Ip = (1 / 2 l) int N_I dx, with the
 * averaged gradient dS_Ip / dx_p = (N_I(x_p + l) - N_I(x_p - l)) / 2 l. Per direction, in
 * grid units (lg = l_p / h, xi = x_p - x_I): the piecewise quadratic 1 - (xi^2 + l^2) / 2l
 * for |xi| < l, 1 - |xi| to 1 - l, (1 + l - |xi|)^2 / 4l to 1 + l (gimp_node). It is C1, and
 * reaches |xi| < 1 + lg only: with lg <= 1/2 (l_p <= h / 2, one particle per cell or more
 * per direction; refused otherwise, _core_module.c and mpm/grid.py) the three nodes from
 * floor(xg - 1/2) hold the whole support, as for the quadratic B-spline.
 *
 * Axisymmetric uGIMP (Nairn & Guilkey 2015): the particle is the ring of rectangle
 * [r_p - l, r_p + l] x [z_p - l, z_p + l] and its volume per radian V_p = 2l r_p 2l. Every
 * integral over it carries the weight r, so in r (gimp_axi_r):
 *     w  = (1 / 2l r_p) int N_I r dr         = S + M / r_p        (mass, momentum, v_p)
 *     dw = (1 / 2l r_p) int dN_I/dr r dr     = dS + (N(xi + l) + N(xi - l)) / 2 r_p - S / r_p
 *     wp = (1 / 2l)     int N_I dr           = S                  (the hoop term, N / r:
 *                                                                  its r cancels the weight)
 * with the first moment M = (1 / 2l) int N_I (x - x_p) dx (grid units; gimp_node gives its
 * branches: -xi (3 l^2 - xi^2) / 6l, -sgn(xi) l^2 / 3, sgn(xi) e^2 (e - 3l) / 12l with
 * e = 1 + l - |xi|). These are exact integrals of the weak form over the
 * particle's ring, so a uniform stress is in discrete equilibrium at every node, the axis
 * included (tests/test_gimp.py). A particle nearer the axis than l reaches the ghost nodes
 * behind it; grid.c folds them onto their mirror nodes, and the part of the ring at r < 0,
 * weighted by r < 0, then cancels its mirror image: the particle acts as the ring
 * [l - r_p, l + r_p], inside r >= 0, of the same weighted volume 2 l r_p.
 *
 * CPDI1 (Sadeghirad, Brannon & Burghardt 2011): the particle domain is the parallelogram
 * x_p + F [-l, l]^2, l the half-width of the undeformed domain (half the initial particle
 * spacing, as uGIMP's l_p) and F the particle's tracked deformation gradient (p_F), with edge
 * half-vectors r1 = F (l, 0) and r2 = F (0, l) and corners x_1 = x_p - r1 - r2,
 * x_2 = x_p + r1 - r2, x_3 = x_p + r1 + r2, x_4 = x_p - r1 + r2. The grid's linear hat N_I is
 * replaced over the domain by its interpolation from the four corner values, and the weight
 * and gradient are that interpolant's averages over the domain (the paper's eqs.):
 *     S_Ip      = 1/4 sum_c N_I(x_c)
 *     grad S_Ip = sum_c N_I(x_c) g_c,  g_1 = -g_3 = (r1y - r2y, r2x - r1x) / A,
 *                                      g_2 = -g_4 = (r1y + r2y, -r1x - r2x) / A,
 * A = 4 (r1 x r2) = 4 l^2 det F the domain's area (the boundary integral of the interpolant
 * edge by edge). Both are linear in the corner values, so P2G and G2P go corner by corner,
 * each corner on its own 2 x 2 linear stencil (cpdi_corners): a stretched domain costs no
 * more than a square one, and no stencil bound is needed. They sum to one and to zero over
 * the nodes at any F, and reproduce linear fields (sum_I S_Ip x_I = x_p). The support is the
 * corners' cells: a particle whose corners leave the grid's nodes [0, nx - 1) x [0, ny - 1)
 * stops the run as having left the grid (cpdi_status), and one whose det F <= 0 (an inverted
 * or collapsed domain: A <= 0) as non-finite; before that check, a weight computation at
 * A <= 0 uses 1 / A = 0 (no NaN reaches the grid). The USL step takes the linear spline's
 * modified update for CPDI (step.c: a thin domain straddling a node line is a sliver). APIC
 * (D_p of a deformed domain) and the nonlocal fluidity's projection are not built; both are
 * refused (_core_module.c, mpm/config.py).
 *
 * Axisymmetric CPDI (r-z, x = r; the ring integrals of Nairn & Guilkey 2015 applied to the
 * corner interpolant N^_I): the domain's ring has volume per radian A r_p (r_p is its
 * centroid), and
 *     S_Ip      = (1 / A r_p) int N^_I r dA      = sum_c N_I(x_c) (2 r_p + r_c) / 12 r_p
 *     grad S_Ip = (1 / A r_p) int grad N^_I r dA = sum_c N_I(x_c) g_c,
 *     g_c = [(2 r_c + r_c+1) n_c + (r_c-1 + 2 r_c) n_c-1] / (6 A r_p) - e_r / 4 r_p
 * (the divergence theorem: the edges' integral of N^ r n, n_c the outward normal times the
 * length of edge c -> c + 1, on which N^ and r are linear, minus int N^ grad r), and the hoop
 * terms (force -V_p sigma_tt N / r, rate v_r / r) take the plain average 1/4 sum_c N_I(x_c),
 * the ring's r cancelling the 1 / r. These sum to one and zero at any F; a uniform stress on
 * domains that tile is in discrete equilibrium at every node. A corner at r < 0 (a domain
 * over the axis) lands on the ghost nodes, which grid.c folds onto their mirrors: as for
 * uGIMP, the part at r < 0, weighted by r < 0, cancels against its mirror image, and the mass
 * and partition of unity are kept exactly (no clipping). Its factor (2 r_p + r_c) / 12 r_p
 * would turn negative only past r_c = -2 r_p (not guarded: the lattice starts at r_p >= l).
 *
 * The domain bound (g->cpdi_aspect, solver.cpdi_max_aspect, default 4): the domain is
 * x_p + Fd [-l, l]^2, Fd = F while the domain's aspect ratio (the ratio l1 / l2 of F's
 * principal stretches) is at most A; past it, Fd keeps F's rotation, principal axes and
 * determinant (the domain's area is the particle's volume, as in CPDI1) and takes the
 * stretches sqrt(J A) and sqrt(J / A) (cpdi_domain). Why a bound and why this one: in the
 * granular collapse CPDI1's domains follow the shear of the flowing layer into needles
 * (aspect 128, 11 times their initial length, at a = 2.7 and 32 cells) whose thin width
 * straddles node lines (the linear spline's sliver) and whose length couples nodes six cells
 * apart, and a particle of the front went non-finite. The models the solver runs with CPDI
 * (elastic at small strain, mu(I), Drucker-Prager: rate forms) never read the domain, only
 * its quadrature: the domain is where the particle's mass and stress are integrated, and a
 * flowing granular layer has no reference shape for it to remember. Keeping the area and
 * orientation and capping the shape changes no conserved sum (any parallelogram centred on
 * x_p gives weights that sum to one, gradients that sum to zero, and reproduces linear
 * fields), leaves every domain within the bound exactly CPDI1, and is continuous at the
 * bound (alpha = 0, beta = 1 there). A = 4 keeps, at J = 1, the thin half-width >= l / 2
 * (h / 8 at 2 x 2 particles per cell) and the long one <= 2 l (h / 2): corners within
 * 2.5 l = 0.63 h of the particle, the cell scale of uGIMP and the quadratic spline. CPDI2
 * (corners tracked, Sadeghirad et al. 2013) was not chosen: its corners follow the same
 * shear and stretch the same way. p_F itself is not changed (the deposit height reads
 * it). A = INFINITY is unbounded CPDI1. This is the domain-limiting idea of Homel, Brannon &
 * Guilkey (2016) (there a limit on the domain's extent), here on its aspect ratio.
 *
 * References: Steffen, Kirby, Berzins (2008), Int. J. Numer. Meth. Eng. 76:922 (B-spline MPM).
 * Bardenhagen & Kober (2004), Comput. Model. Eng. Sci. 5:477 (GIMP). Nairn & Guilkey (2015),
 * Int. J. Numer. Meth. Eng. 101:127 (axisymmetric GIMP). Sadeghirad, Brannon & Burghardt (2011),
 * Int. J. Numer. Meth. Eng. 86:1435 (CPDI). Homel, Brannon & Guilkey (2016), Int. J. Numer.
 * Meth. Eng. 107:31 (CPDI domain scaling).
 */
#ifndef MPM_SHAPE_H
#define MPM_SHAPE_H

#include <math.h>
#include "mpm.h"

/* One node's uGIMP terms (header), xi = (x_p - x_I) / h, lg = l_p / h, by Bardenhagen &
 * Kober's branches on r = |xi|: the weight s, its derivative ds (d/dx_p, per grid unit),
 * and for the axisymmetric form the first moment m and q = (N(xi + l) + N(xi - l)) / 2 - s.
 * Each branch is written in e = 1 + l - r where the support ends, so that a particle at
 * its edge (on the 2 x 2 lattice every particle is: r = 1 + l exactly) gets s ~ e^2 and
 * ds ~ e from the same e. (A difference of the hat's antiderivative, 1/2 + t - t|t| / 2,
 * was tried first: its round-off left a node weights ~1e-30 beside gradients ~1e-14, and a
 * wave pulse went non-finite in three steps.) */
MPM_HOT void gimp_node(double xi, double lg, double *s, double *ds, double *m, double *q)
{
    const double r = fabs(xi), sg = xi < 0.0 ? -1.0 : 1.0, inv_l = 1.0 / lg;
    const double e = 1.0 + lg - r;
    if (r < lg) { /* the particle covers the node */
        *s = 1.0 - 0.5 * (xi * xi + lg * lg) * inv_l;
        *ds = -xi * inv_l;
        *m = -xi * (3.0 * lg * lg - xi * xi) * inv_l / 6.0;
        *q = 0.5 * (xi * xi - lg * lg) * inv_l;
    } else if (r <= 1.0 - lg) { /* inside one linear piece of the hat */
        *s = 1.0 - r;
        *ds = -sg;
        *m = -sg * lg * lg / 3.0;
        *q = 0.0;
    } else if (e > 0.0) { /* over the end of the support */
        *s = 0.25 * e * e * inv_l;
        *ds = -0.5 * sg * e * inv_l;
        *m = sg * e * e * (e - 3.0 * lg) * inv_l / 12.0;
        *q = 0.25 * e * (2.0 * lg - e) * inv_l;
    } else {
        *s = *ds = *m = *q = 0.0;
    }
}

MPM_HOT int shape_1d(int shape, double xg, double lg, int *base, double w[3], double dw[3])
{
    if (shape == SHAPE_LINEAR) {
        double b = floor(xg);
        double f = xg - b;
        *base = (int)b;
        w[0] = 1.0 - f;
        w[1] = f;
        w[2] = 0.0;
        dw[0] = -1.0;
        dw[1] = 1.0;
        dw[2] = 0.0;
        return 2;
    } else if (shape == SHAPE_GIMP) {
        double b = floor(xg - 0.5);
        double f = xg - b; /* in [0.5, 1.5) */
        *base = (int)b;
        for (int k = 0; k < 3; k++) {
            double m, q;
            gimp_node(f - k, lg, &w[k], &dw[k], &m, &q);
        }
        return 3;
    } else {
        double b = floor(xg - 0.5);
        double f = xg - b; /* in [0.5, 1.5) */
        double a0 = 1.5 - f, a1 = f - 1.0, a2 = f - 0.5;
        *base = (int)b;
        w[0] = 0.5 * a0 * a0;
        w[1] = 0.75 - a1 * a1;
        w[2] = 0.5 * a2 * a2;
        dw[0] = -a0;
        dw[1] = -2.0 * a1;
        dw[2] = a2;
        return 3;
    }
}

/* Axisymmetric uGIMP in r (header): xg = (r - ox) / h, rg = r / h; w, dw the r-weighted
 * weights and gradients, wp the plain averages (the hoop term's). */
MPM_HOT void gimp_axi_r(double xg, double rg, double lg, int *base, double w[3], double dw[3],
                        double wp[3])
{
    double b = floor(xg - 0.5);
    double f = xg - b;
    const double inv_r = 1.0 / rg;
    *base = (int)b;
    for (int k = 0; k < 3; k++) {
        double s, ds, m, q;
        gimp_node(f - k, lg, &s, &ds, &m, &q);
        wp[k] = s;
        w[k] = s + m * inv_r;
        dw[k] = ds + q * inv_r;
    }
}

/* The x-direction (r) weights of a particle at x [m]: the r-weighted ones for axisymmetric
 * uGIMP, else shape_1d's (wp = w) */
MPM_HOT void shape_x(const mpm_grid *g, int shape, int axisym, double x, int *base, double w[3],
                     double dw[3], double wp[3])
{
    const double xg = (x - g->ox) * g->inv_h;
    if (shape == SHAPE_GIMP && axisym) {
        gimp_axi_r(xg, x * g->inv_h, g->lp_g, base, w, dw, wp);
    } else {
        shape_1d(shape, xg, g->lp_g, base, w, dw);
        for (int k = 0; k < 3; k++) wp[k] = w[k];
    }
}

/* Whether a particle at grid coordinates (gx, gy) has its whole support on the grid (false
 * for NaN). Not for CPDI (its support is its corners': cpdi_status). */
MPM_HOT int support_inside(const mpm_grid *g, double gx, double gy)
{
    const int three =
        g->shape == SHAPE_QUADRATIC || g->shape == SHAPE_GIMP; /* 3 nodes from floor(x - 1/2) */
    const double lo = three ? 0.5 : 0.0;
    const double hix = three ? g->nx - 1.5 : g->nx - 1.0;
    const double hiy = three ? g->ny - 1.5 : g->ny - 1.0;
    return gx >= lo && gx < hix && gy >= lo && gy < hiy;
}

/* ---- CPDI1 (header) ---------------------------------------------------------------------- */

/* The four corners of a CPDI particle: corner c's first node (bx, by), its linear hat values
 * at nodes bx + a, by + b (wx[c][a] wy[c][b]), its factor wc of the weight (S_Ip = sum_c
 * N_I(x_c) wc[c]: 1/4 in plane strain, the r-weighted (2 r_p + r_c) / 12 r_p in r-z) and its
 * gradient vector g_c [1/m], grad S_Ip = sum_c N_I(x_c) g_c. The hoop terms' plain average
 * is 1/4 sum_c N_I(x_c) in both. */
typedef struct {
    int bx[4], by[4];
    double wx[4][2], wy[4][2];
    double gx[4], gy[4];
    double wc[4];
} cpdi_corners;

/* corner signs (x_c = x_p + sx r1 + sy r2), counter-clockwise */
#define CPDI_SX(c) ((c) == 1 || (c) == 2 ? 1.0 : -1.0)
#define CPDI_SY(c) ((c) >= 2 ? 1.0 : -1.0)

/* The domain's own gradient Fd (xx, xy, yx, yy) from the particle's F, the bound on its
 * aspect ratio (header, "The domain bound"). With F = R U (polar decomposition) and U's
 * principal stretches l1 >= l2 (the singular values of F, l1 + l2 = |(F00 + F11, F10 - F01)|,
 * l1 - l2 = |(F00 - F11, F10 + F01)|): Fd = F while l1 <= A l2 (A = g->cpdi_aspect), else
 * Fd = R f(U), f replacing the stretches by sqrt(J A), sqrt(J / A) (J = l1 l2 = det F kept)
 * on the same principal axes; for a 2 x 2 symmetric U, f(U) = alpha I + beta U (Cayley-
 * Hamilton), so Fd = alpha R + beta F. det F <= 0 or a non-finite F is passed on unchanged
 * (cpdi_status stops the run). */
MPM_HOT void cpdi_domain(const mpm_grid *g, const double *F, double Fd[4])
{
    const double a = F[0] + F[3], b = F[2] - F[1], c = F[0] - F[3], d = F[2] + F[1];
    const double p = sqrt(a * a + b * b), q = sqrt(c * c + d * d); /* l1 + l2, l1 - l2 */
    const double det = F[0] * F[3] - F[1] * F[2];
    const double A = g->cpdi_aspect;
    if (!(det > 0.0) || !(p + q > A * (p - q))) { /* within the bound (or NaN / A = inf) */
        for (int k = 0; k < 4; k++) Fd[k] = F[k];
        return;
    }
    const double l1 = 0.5 * (p + q), l2 = 0.5 * (p - q);
    const double f1 = sqrt(det * A), f2 = sqrt(det / A);
    const double beta = (f1 - f2) / q, alpha = (l1 * f2 - l2 * f1) / q;
    const double cs = a / p, sn = b / p; /* R = [[cs, -sn], [sn, cs]] */
    Fd[0] = alpha * cs + beta * F[0];
    Fd[1] = -alpha * sn + beta * F[1];
    Fd[2] = alpha * sn + beta * F[2];
    Fd[3] = alpha * cs + beta * F[3];
}

/* The domain's edge half-vectors r = (r1x, r1y, r2x, r2y) [m] and its corners (xc, yc) [m],
 * x_c = x_p + sx r1 + sy r2: the one place they are computed, so that the weights
 * (cpdi_corners_of), the support box (support_extent) and the grid check (cpdi_status) see
 * bitwise the same corner, and a corner on a node line gets the same first node in each */
MPM_HOT void cpdi_frame(const mpm_grid *g, const double *xp, const double *F, double r[4],
                        double xc[4], double yc[4])
{
    const double l = g->lp_g * g->h;
    double Fd[4];
    cpdi_domain(g, F, Fd);
    r[0] = l * Fd[0];
    r[1] = l * Fd[2];
    r[2] = l * Fd[1];
    r[3] = l * Fd[3];
    for (int k = 0; k < 4; k++) {
        const double sx = CPDI_SX(k), sy = CPDI_SY(k);
        xc[k] = xp[0] + sx * r[0] + sy * r[2];
        yc[k] = xp[1] + sx * r[1] + sy * r[3];
    }
}

/* the margin (grid units) kept between a corner and the grid's last cell edge, so that the
 * corner never rounds onto the edge */
#define CPDI_EDGE 1e-9

/* STATUS_OK, STATUS_LEFT_GRID when a corner is off the nodes [0, nx - 1) x [0, ny - 1)
 * (with the CPDI_EDGE margin), STATUS_NONFINITE for a non-finite value or det F <= 0 */
MPM_HOT int cpdi_status(const mpm_grid *g, const double *xp, const double *F)
{
    const double det = F[0] * F[3] - F[1] * F[2];
    double r[4], xc[4], yc[4];
    cpdi_frame(g, xp, F, r, xc, yc);
    int finite = det > 0.0, in = 1;
    for (int k = 0; k < 4; k++) {
        const double gx = (xc[k] - g->ox) * g->inv_h, gy = (yc[k] - g->oy) * g->inv_h;
        finite = finite && isfinite(gx + gy);
        in = in && gx >= CPDI_EDGE && gx < g->nx - 1.0 - CPDI_EDGE && gy >= CPDI_EDGE
             && gy < g->ny - 1.0 - CPDI_EDGE;
    }
    if (!finite) return STATUS_NONFINITE;
    return in ? STATUS_OK : STATUS_LEFT_GRID;
}

/* Corner c's node and its two hat values along one axis at grid coordinate xg; the node is
 * clamped into [0, n - 2] (a no-op for a particle that passed cpdi_status: a guard that no
 * write leaves the grid; a NaN coordinate clamps to 0, since both comparisons with it are
 * false). A corner on a node line (xg an integer) takes that node as its first, weight 1, and
 * the next at weight 0: the same floor as support_box's. */
MPM_HOT void cpdi_axis(double xg, int n, int *base, double w[2])
{
    double b = floor(xg);
    b = !(b >= 0.0) ? 0.0 : b > n - 2.0 ? n - 2.0 : b;
    const double f = xg - b;
    *base = (int)b;
    w[0] = 1.0 - f;
    w[1] = f;
}

/* The corners of the particle at xp [m] with deformation gradient F (xx, xy, yx, yy): those
 * of its bounded domain x_p + Fd [-l, l]^2 (cpdi_domain). In r-z (axisym, x = r) the weights
 * are the r-weighted averages of the corner interpolant over the domain's ring (header,
 * "Axisymmetric CPDI"): wc = (2 r_p + r_c) / 12 r_p and
 *     g_c = [(2 r_c + r_c+1) n_c + (r_c-1 + 2 r_c) n_c-1] / (6 A r_p) - e_r / (4 r_p),
 * n_c the outward normal times the length of edge c (corner c -> c + 1). */
MPM_HOT void cpdi_corners_of(const mpm_grid *g, const double *xp, const double *F, cpdi_corners *c,
                             const int axisym)
{
    double r[4], xc[4], yc[4];
    cpdi_frame(g, xp, F, r, xc, yc);
    const double r1x = r[0], r1y = r[1], r2x = r[2], r2y = r[3];
    const double area = 4.0 * (r1x * r2y - r1y * r2x);
    const double inv_a = area > 0.0 ? 1.0 / area : 0.0; /* A <= 0 stops the run (header) */
    if (!axisym) {
        const double g1x = (r1y - r2y) * inv_a, g1y = (r2x - r1x) * inv_a;
        const double g2x = (r1y + r2y) * inv_a, g2y = -(r1x + r2x) * inv_a;
        c->gx[0] = g1x;
        c->gy[0] = g1y;
        c->gx[1] = g2x;
        c->gy[1] = g2y;
        c->gx[2] = -g1x;
        c->gy[2] = -g1y;
        c->gx[3] = -g2x;
        c->gy[3] = -g2y;
        for (int k = 0; k < 4; k++) c->wc[k] = 0.25;
    } else {
        const double rp = xp[0], inv_r = 1.0 / rp;
        double dr[4], dz[4], nx[4], nz[4];
        for (int k = 0; k < 4; k++) { /* the corners relative to x_p */
            dr[k] = CPDI_SX(k) * r1x + CPDI_SY(k) * r2x;
            dz[k] = CPDI_SX(k) * r1y + CPDI_SY(k) * r2y;
        }
        for (int k = 0; k < 4; k++) { /* edge k: corner k -> k + 1, outward normal x length */
            const int k1 = (k + 1) & 3;
            nx[k] = dz[k1] - dz[k];
            nz[k] = dr[k] - dr[k1];
        }
        const double s = inv_a * inv_r / 6.0;
        for (int k = 0; k < 4; k++) {
            const int k1 = (k + 1) & 3, km = (k + 3) & 3;
            const double a = 3.0 * rp + 2.0 * dr[k] + dr[k1]; /* 2 r_k + r_k+1 */
            const double b = 3.0 * rp + dr[km] + 2.0 * dr[k]; /* r_k-1 + 2 r_k */
            c->gx[k] = s * (a * nx[k] + b * nx[km]) - 0.25 * inv_r;
            c->gy[k] = s * (a * nz[k] + b * nz[km]);
            c->wc[k] = 0.25 + dr[k] * inv_r / 12.0;
        }
    }
    for (int k = 0; k < 4; k++) {
        cpdi_axis((xc[k] - g->ox) * g->inv_h, g->nx, &c->bx[k], c->wx[k]);
        cpdi_axis((yc[k] - g->oy) * g->inv_h, g->ny, &c->by[k], c->wy[k]);
    }
}

/* STATUS_OK, or why particle (xp, F) cannot be mapped: its support (CPDI: its corners) off
 * the grid, or a non-finite position (or, CPDI, det F <= 0). F may be NULL but for CPDI. */
MPM_HOT int support_status(const mpm_grid *g, const double *xp, const double *F)
{
    if (g->shape == SHAPE_CPDI) return cpdi_status(g, xp, F);
    const double gx = (xp[0] - g->ox) * g->inv_h, gy = (xp[1] - g->oy) * g->inv_h;
    if (support_inside(g, gx, gy)) return STATUS_OK;
    return isfinite(gx) && isfinite(gy) ? STATUS_LEFT_GRID : STATUS_NONFINITE;
}

/* The rectangle [m] the support is computed from, e = (x min, x max, y min, y max) grown to
 * hold it: the position, or for CPDI the domain's corners */
MPM_HOT void support_extent(const mpm_grid *g, const double *xp, const double *F, double e[4])
{
    if (g->shape == SHAPE_CPDI) { /* the corners as the weights compute them (cpdi_frame) */
        double r[4], xc[4], yc[4];
        cpdi_frame(g, xp, F, r, xc, yc);
        for (int k = 0; k < 4; k++) {
            e[0] = xc[k] < e[0] ? xc[k] : e[0];
            e[1] = xc[k] > e[1] ? xc[k] : e[1];
            e[2] = yc[k] < e[2] ? yc[k] : e[2];
            e[3] = yc[k] > e[3] ? yc[k] : e[3];
        }
        return;
    }
    e[0] = xp[0] < e[0] ? xp[0] : e[0];
    e[1] = xp[0] > e[1] ? xp[0] : e[1];
    e[2] = xp[1] < e[2] ? xp[1] : e[2];
    e[3] = xp[1] > e[3] ? xp[1] : e[3];
}

/* The support box of particles whose positions (CPDI: domain corners, support_extent) span
 * [x_min, x_max] x [y_min, y_max] [m]: floor is monotone, so the extreme positions give the
 * extreme first nodes. */
static inline mpm_box support_box(const mpm_grid *g, double x_min, double x_max, double y_min,
                                  double y_max)
{
    if (!(x_min <= x_max)) return box_empty();
    const int three = g->shape == SHAPE_QUADRATIC || g->shape == SHAPE_GIMP; /* CPDI: linear */
    const double shift = three ? 0.5 : 0.0;
    const int support = three ? 3 : 2;
    const double inv_h = g->inv_h;
    mpm_box b = {(int)floor((x_min - g->ox) * inv_h - shift),
                 (int)floor((x_max - g->ox) * inv_h - shift) + support,
                 (int)floor((y_min - g->oy) * inv_h - shift),
                 (int)floor((y_max - g->oy) * inv_h - shift) + support};
    /* clipped to the grid (a particle beyond it stops the run in G2P) */
    b.i0 = b.i0 < 0 ? 0 : b.i0;
    b.j0 = b.j0 < 0 ? 0 : b.j0;
    b.i1 = b.i1 > g->nx ? g->nx : b.i1;
    b.j1 = b.j1 > g->ny ? g->ny : b.j1;
    return b;
}

#endif
