/*
 * p2g.c -- particle to grid: mass, momentum and internal force.
 *
 *   m_I  = sum_p N_Ip m_p                    (lumped mass)
 *   p_I  = sum_p N_Ip m_p (v_p + C_p (x_I - x_p))   (momentum; C_p = 0 unless APIC,
 *                                                   Jiang et al. 2015, ACM TOG 34:51)
 *   f_I  = - sum_p V_p sigma_p . grad N_Ip - sum_p N_Ip m_p g e_y   (internal force, gravity)
 * Gravity is scattered with the particles (not added on the grid) so that the mirror images
 * folded in by grid.c carry their own, reflected, weight.
 * Axisymmetric (Sulsky & Schreyer 1996, Comput. Methods Appl. Mech. Eng. 139:409): with mass
 * and volume per radian, the radial force has the extra hoop term - V_p sigma_tt N_Ip / r_p.
 * These two terms are the one-point (midpoint) quadrature of - int (s_rr r dN/dr + s_tt N) dr
 * dz over the particle's square of area A_p = V_p / r_p. Exact for linear shape functions,
 * it misses A_p^2 / 24 (2 s_rr + s_tt) d2N/dr2 per particle for the quadratic B-spline (whose
 * knots the 2 x 2 lattice's squares do not straddle); away from the axis the misses cancel
 * under a uniform stress, but at the node r = h, whose support the axis cuts, they add up to
 * an outward force of about 3 % of the stress-gradient part (h / 32 p per particle row).
 * The quadratic spline adds the correction - A_p^2 / 24 (2 s_rr + s_tt) d2N_Ip/dr2, which
 * makes the discrete radial equilibrium of a uniform stress exact at every node.
 * uGIMP integrates these terms exactly over the particle's ring (shape.h: the r-weighted
 * weights and gradients, and the plain averages for the hoop term), so it needs no correction;
 * so does CPDI, for its corner interpolant over its domain's ring (scatter_cpdi).
 *
 * Race-free in parallel, without atomics. The particles are cut in bands of consecutive
 * blocks (mpm.h). With the particles sorted by cell the bands are stacked in rows, and when
 * the node rows of every other band are apart (the band between two of a colour two to
 * three cell rows thick, as the quadratic stencil reaches three node rows; the bands' boxes
 * decide) the even bands scatter into the grid at once, then the odd ones: two colours, no
 * private grid.
 * Otherwise (few particles, or unsorted) thread t scatters its tile into a private copy of
 * the grid (thread 0 into g_node itself, the others into g_work), and the copies are summed
 * over their boxes only.
 * For a fixed thread count the result is deterministic; it differs from one thread's in
 * the order of summation only.
 */
#include <limits.h>
#include <string.h>
#include "mpm.h"
#include "shape.h"

/* CPDI1 (shape.h): corner by corner, each on its 2 x 2 linear stencil. Node I gets
 *     m_I += m_p S_Ip,  p_I += m_p S_Ip v_p,  f_I += -V_p sigma_p . grad S_Ip - S_Ip m_p g e_y
 * with S_Ip = sum_c N_I(x_c) wc_c and grad S_Ip = sum_c N_I(x_c) g_c, summed here as corner
 * c's share N_I(x_c) (m_p wc_c, m_p v_p wc_c, -V_p sigma_p . g_c - m_p g wc_c e_y). In r-z
 * (shape.h, "Axisymmetric CPDI") wc_c and g_c are the r-weighted ones and the radial force
 * adds the hoop term -V_p sigma_tt Sbar_Ip / r_p with the plain average Sbar_Ip = 1/4 sum_c
 * N_I(x_c): together the exact integral of the weak form over the domain's ring for the
 * corner interpolant of N_I. FLIP (APIC is refused, _core_module.c). The numpy twin sums
 * S_Ip first, node by node: equal to round-off. */
MPM_HOT void scatter_cpdi(const mpm_grid *g, const mpm_particles *p, double gravity, double *gn,
                          ptrdiff_t lo, ptrdiff_t hi, const int axisym)
{
    const int nx = g->nx;
    for (ptrdiff_t i = lo; i < hi; i++) {
        cpdi_corners c;
        cpdi_corners_of(g, p->x + 2 * i, p->F + P_F_COLS * i, &c, axisym);
        const double m = p->mass[i];
        const double vol = p->J[i] * p->vol0[i];
        const double *s = p->stress + 4 * i;
        const double hoop = axisym ? 0.25 * vol * s[3] / p->x[2 * i] : 0.0;
        for (int k = 0; k < 4; k++) {
            const double qm = c.wc[k] * m;
            const double qmv0 = qm * p->v[2 * i], qmv1 = qm * p->v[2 * i + 1];
            const double fx = -vol * (s[0] * c.gx[k] + s[2] * c.gy[k]) - hoop;
            const double fy = -vol * (s[2] * c.gx[k] + s[1] * c.gy[k]) - qm * gravity;
            for (int b = 0; b < 2; b++) {
                double *node = gn + ((ptrdiff_t)(c.by[k] + b) * nx + c.bx[k]) * G_NF;
                for (int a = 0; a < 2; a++, node += G_NF) {
                    const double N = c.wx[k][a] * c.wy[k][b];
                    node[0] += N * qm;
                    node[1] += N * qmv0;
                    node[2] += N * qmv1;
                    node[3] += N * fx;
                    node[4] += N * fy;
                }
            }
        }
    }
}

/* What a particle adds to node (a, b) of its stencil (3 x 3 quadratic and uGIMP, 2 x 2 linear)
 * separates into x-factors times y-factors,
 *     node[a, b, f] += wy[b] P[a, f] + dwy[b] Q[a, f] + b wy[b] R[a, f],
 * with P, Q, R formed once per node column a; the shape, the geometry and the transfer are
 * compile-time constants in each variant below, so the stencil loops unroll. (The sums
 * are those of the formulas above, summed in this order; the numpy twin sums node by
 * node: equal to round-off.) */
MPM_HOT void scatter_separable(const mpm_grid *g, const mpm_particles *p, double gravity,
                               double *gn, ptrdiff_t lo, ptrdiff_t hi, const int shape,
                               const int axisym, const int affine)
{
    if (shape == SHAPE_CPDI) { /* not separable: its own scatter (a compile-time branch) */
        scatter_cpdi(g, p, gravity, gn, lo, hi, axisym);
        return;
    }
    const int S = shape == SHAPE_LINEAR ? 2 : 3;
    const int nx = g->nx;
    const double inv_h = g->inv_h, h = g->h;
    for (ptrdiff_t i = lo; i < hi; i++) {
        double wx[3], wy[3], dwx[3], dwy[3], wpx[3];
        int bx, by;
        /* x: r-weighted under axisymmetric uGIMP, wpx the hoop term's weights (shape.h) */
        shape_x(g, shape, axisym, p->x[2 * i], &bx, wx, dwx, wpx);
        shape_1d(shape, (p->x[2 * i + 1] - g->oy) * inv_h, g->lp_g, &by, wy, dwy);
        const double m = p->mass[i], mg = m * gravity;
        const double vol = p->J[i] * p->vol0[i], vh = vol * inv_h;
        const double *s = p->stress + 4 * i;
        const double hoop = axisym ? vol * s[3] / p->x[2 * i] : 0.0;
        /* the radial quadrature's correction (header): A_p^2 / 24 (2 s_rr + s_tt) / h^2 */
        const double area = axisym ? vol / p->x[2 * i] : 0.0;
        const double curv = axisym && shape == SHAPE_QUADRATIC
                                ? area * area / 24.0 * (2.0 * s[0] + s[3]) * inv_h * inv_h
                                : 0.0;
        double mvx = m * p->v[2 * i], mvy = m * p->v[2 * i + 1], cx = 0.0, cy = 0.0, rx = 0.0,
               ry = 0.0;
        const double dx0 = g->ox + bx * h - p->x[2 * i], dy0 = g->oy + by * h - p->x[2 * i + 1];
        if (affine) { /* m C (x_I - x_p) = m (C0 dx + C1 dy, C2 dx + C3 dy) */
            const double *C = p->C + 4 * i;
            mvx += m * (C[0] * dx0 + C[1] * dy0);
            mvy += m * (C[2] * dx0 + C[3] * dy0);
            cx = m * C[0] * h;
            cy = m * C[2] * h; /* per node step in x */
            rx = m * C[1] * h;
            ry = m * C[3] * h; /* per node step in y */
        }
        double *row = gn + ((ptrdiff_t)by * nx + bx) * G_NF;
        const ptrdiff_t stride = (ptrdiff_t)nx * G_NF;
        for (int a = 0; a < S; a++) {
            /* the x-factors of node column a; the (x, y) slot pairs 1-2 (momentum) and 3-4
             * (force) as two-double vectors (see g2p.c) */
            const double w = wx[a], dw = dwx[a] * vh;
            const double p0 = w * m;
            const v2d p12 = {w * (mvx + a * cx), w * (mvy + a * cy)};
            const double wrr = a == 1 ? -2.0 : 1.0; /* the quadratic's h^2 d2N/dx2 */
            const v2d p34 = {-(s[0] * dw + hoop * wpx[a] + curv * wrr), -(s[2] * dw + mg * w)};
            const v2d q34 = {-s[2] * vh * w, -s[1] * vh * w};
            const v2d r12 = {w * rx, w * ry};
            for (int b = 0; b < S; b++) {
                double *node = row + b * stride + G_NF * a;
                const double cw = wy[b], cd = dwy[b];
                node[0] += cw * p0;
                v2du *n12 = (v2du *)(node + 1), *n34 = (v2du *)(node + 3);
                if (affine)
                    *n12 += cw * p12 + (b * cw) * r12;
                else
                    *n12 += cw * p12;
                *n34 += cw * p34 + cd * q34;
            }
        }
    }
}

// clang-format off
#define SCATTER_VARIANT(suffix, shape, axisym, affine)                                        \
    static void scatter_##suffix(const mpm_grid *g, const mpm_particles *p, double gr,        \
                                 double *gn, ptrdiff_t lo, ptrdiff_t hi)                       \
    { scatter_separable(g, p, gr, gn, lo, hi, shape, axisym, affine); }
MPM_VARIANTS(SCATTER_VARIANT)

typedef void (*scatter_fn)(const mpm_grid *, const mpm_particles *, double, double *,
                           ptrdiff_t, ptrdiff_t);
#define SCATTER_NAME(suffix, shape, axisym, affine) scatter_##suffix,
static const scatter_fn scatter_variants[MPM_N_VARIANTS] = {MPM_VARIANTS(SCATTER_NAME)};
// clang-format on

/* the particles lo..hi-1 into the grid gn (added to what it holds) */
static void scatter_range(const mpm_grid *g, const mpm_particles *p, double gravity, double *gn,
                          ptrdiff_t lo, ptrdiff_t hi)
{
    scatter_variants[mpm_variant(g)](g, p, gravity, gn, lo, hi);
}

/* zero the nodes of row j of box b in grid gn */
static void clear_row(const mpm_grid *g, double *gn, mpm_box b, int j)
{
    if (b.i0 >= b.i1) return;
    memset(gn + ((ptrdiff_t)j * g->nx + b.i0) * G_NF, 0,
           (size_t)(b.i1 - b.i0) * G_NF * sizeof(double));
}

/* zero the nodes of box b in grid gn */
static void clear_box(const mpm_grid *g, double *gn, mpm_box b)
{
    for (int j = b.j0; j < b.j1; j++) clear_row(g, gn, b, j);
}

/* The two colours pay for large tiles only. With small ones the private grids are small
 * too, and each thread keeps its tile's particles and grid in its own cache from one step
 * to the next (two threads, the bench column, alternating runs: at 5,000 particles a tile
 * the colours were 9 % slower, at 50,000 and 200,000 4-6 % faster). 16,384 particles hold
 * about 2 MB of state, a core's L2 cache here. */
#define COLOUR_MIN_TILE 16384

/* The finest bands, of 1, 2, 4 or 8 consecutive blocks, that stack in two colours: every
 * band of a colour (band index % 2) lies in rows above the last one of that colour, so the
 * bands of one colour share no node. 0 when no band size does (few particles, unsorted). */
static int band_blocks(const mpm_box *bbox, int n_blocks)
{
    for (int size = 1; size <= MPM_BLOCKS / 2; size *= 2) {
        int top[2] = {INT_MIN, INT_MIN}, stacked = 1;
        for (int k = 0; k < n_blocks / size && stacked; k++) {
            mpm_box u = box_empty();
            for (int b = k * size; b < (k + 1) * size; b++) u = box_union(u, bbox[b]);
            if (box_is_empty(u)) continue;
            stacked = u.j0 >= top[k % 2];
            top[k % 2] = u.j1;
        }
        if (stacked) return size;
    }
    return 0;
}

int mpm_p2g_bands(const mpm_particles *p, int threads, const mpm_box *bbox)
{
    if (threads <= 1 || bbox == NULL || p->n / threads < COLOUR_MIN_TILE) return 0;
    return band_blocks(bbox, MPM_BLOCKS * threads);
}

void mpm_p2g_boxed(const mpm_grid *g, const mpm_particles *p, double gravity, double *g_node,
                   double *g_work, int threads, mpm_box clear, mpm_box region, const mpm_box *tbox,
                   const mpm_box *bbox)
{
    const ptrdiff_t len = (ptrdiff_t)g->nx * g->ny * G_NF;
    if (threads <= 1) {
        clear_box(g, g_node, clear);
        scatter_range(g, p, gravity, g_node, 0, p->n);
        return;
    }
    const int nt = threads;
    const int size = mpm_p2g_bands(p, nt, bbox);
    if (size > 0) {
        /* Two colours: the even bands scatter into g_node side by side, then the odd ones;
         * no private grid is cleared or summed. Sorted by cell, the bands stack in rows, and
         * a band two or three rows of cells thick keeps its neighbours apart. The bands of a colour
         * are dealt out as threads come free (thin bands, so that a slower thread keeps
         * the other waiting for one band at most); where two bands share a node the even
         * one adds first, whoever scatters them. */
        const int n_pairs = MPM_BLOCKS * nt / size / 2;
#pragma omp parallel num_threads(threads)
        {
#pragma omp for schedule(static)
            for (int j = clear.j0; j < clear.j1; j++) clear_row(g, g_node, clear, j);
            for (int colour = 0; colour < 2; colour++) {
#pragma omp for schedule(dynamic, 1)
                for (int q = 0; q < n_pairs; q++) {
                    const int k = 2 * q + colour;
                    scatter_range(g, p, gravity, g_node, block_start(p->n, k * size, nt),
                                  block_start(p->n, (k + 1) * size, nt));
                }
            }
        }
        return;
    }
/* tile t (mpm.h) into grid t (0: g_node itself); one tile per thread when OpenMP grants
 * them all, still correct when it grants fewer. Thread 0 clears g_node itself before it
 * scatters into it: no barrier between the clear and the scatter (a clear shared out by
 * rows needed one) */
#pragma omp parallel num_threads(threads)
    {
#pragma omp for schedule(static)
        for (int t = 0; t < nt; t++) {
            double *gn = t == 0 ? g_node : g_work + (t - 1) * len;
            clear_box(g, gn, t == 0 ? clear : tbox[t]);
            scatter_range(g, p, gravity, gn, tile_start(p->n, t, nt), tile_start(p->n, t + 1, nt));
        }
/* each row of the region: add the private grids where their boxes cover it (rows
 * dealt out in turn: the boxes cover some rows only) */
#pragma omp for schedule(static, 1)
        for (int j = region.j0; j < region.j1; j++) {
            for (int u = 1; u < nt; u++) {
                const mpm_box b = tbox[u];
                if (j < b.j0 || j >= b.j1 || b.i0 >= b.i1) continue;
                const ptrdiff_t k0 = ((ptrdiff_t)j * g->nx + b.i0) * G_NF;
                const ptrdiff_t k1 = ((ptrdiff_t)j * g->nx + b.i1) * G_NF;
                const double *w = g_work + (u - 1) * len;
                for (ptrdiff_t k = k0; k < k1; k++) g_node[k] += w[k];
            }
        }
    }
}

void mpm_p2g(const mpm_grid *g, const mpm_particles *p, double gravity, double *g_node,
             double *g_work, int threads)
{
    mpm_box tbox[256];
    const int nt = threads < 1 ? 1 : threads > 256 ? 256 : threads;
    for (int t = 0; t < nt; t++) tbox[t] = box_full(g);
    mpm_p2g_boxed(g, p, gravity, g_node, g_work, nt, box_full(g), box_full(g), tbox, NULL);
}
