/*
 * g2p.c -- grid to particle, then the stress update (USL: the stress is updated last, from
 * the new grid velocity).
 *
 *   v_pic = sum_I N_Ip v_I,   v_p <- flip (v_p + sum_I N_Ip dv_I) + (1 - flip) v_pic
 *   APIC instead (Jiang et al. 2015): v_p <- v_pic and the affine matrix
 *   C_p = D_p^-1 sum_I N_Ip v_I (x) (x_I - x_p), D_p = h^2 / 4 I for the quadratic B-spline;
 *   with linear shape functions D_p = diag(f_x (1 - f_x), f_y (1 - f_y)) h^2 (f the particle's
 *   place in its cell), which varies: linear APIC keeps Jiang et al.'s B_p form, B_p from the
 *   grid at the old position, D_p at the new one, C_p = B_p D_p(x_p^new)^-1 (their angular
 *   momentum proof moves the particle between the two; f (1 - f) is floored at 1e-12, and
 *   C_p (x_I - x_p) N_Ip = B_p grad N_Ip stays bounded). Its strain rate is that of v_p
 *   mapped alone (step.c): with C_p in the strain's map
 *   - C_p = L_p of the updated grid (dt f_I / m_I from the nodes that hold a sliver of a
 *     particle's mass, step.c) let a translating block go non-finite at step 132-138
 *     (MUSL, USF);
 *   - C_p = the gradient of the remap, fed into the next remap, grew the translating block's
 *     stress x1.036 a step (non-finite at step 1286, USL), and mapped without C_p that C_p
 *     lost a spinning block's angular momentum in 400 steps.
 *   x_p  <- x_p + dt v_pic,   L_p = sum_I v_I (x) grad N_Ip
 *   J_p  <- J_p det(I + dt L_p) (1 + dt v_r / r axisymmetric),   rho_p = m_p / (J_p V0_p)
 *   F_p  <- (I + dt L_p) F_p in plane, F_tt <- (1 + dt v_r / r) F_tt (hoop), when tracked:
 *           the same increment as J's, so det F = J to round-off
 * CPDI1 gathers corner by corner (gather_cpdi; shape.h).
 * A particle whose support would leave the grid, or any non-finite value, stops the step
 * loop with STATUS_LEFT_GRID / STATUS_NONFINITE and the index of such a particle (the
 * lowest in the loop's order: with sorting on, the first in cell order).
 */
#include <math.h>
#include "mpm.h"
#include "shape.h"
#include "constitutive.h"

/* Velocity gradient and the gathered sums of one particle. */
typedef struct {
    double v[2], dv[2]; /* sum N v_I, sum N dv_I */
    double L[4];        /* sum v_I (x) grad N: xx, xy, yx, yy */
    double B[4];        /* sum N v_I (x) (x_I - x_p): xx, xy, yx, yy */
    double vr;          /* the hoop rate's radial velocity: sum N v_x,I, but with the plain
                         * (not r-weighted) averages under axisymmetric uGIMP (shape.h) */
} gathered;

/* For each node column a of the stencil (3 x 3 quadratic and uGIMP, 2 x 2 linear) the nodes are
 * first summed with the y-factors wy[b], dwy[b], b wy[b], then contracted with the
 * x-factors; shape and transfer are compile-time constants in each variant. Equal to the
 * node-by-node sums of the formulas above to round-off. The x and y components go
 * together as two-double vectors (v2d, GCC/Clang vector extensions: SSE2 on x86-64), not
 * as small arrays: arrays filled element by element and read back as vectors stalled on
 * failed store-to-load forwarding (a tenth of the whole gather). */
MPM_HOT void gather_separable(const mpm_grid *g, const double *g_node, const double *xp,
                              gathered *o, const int shape, const int axisym, const int affine)
{
    const int S = shape == SHAPE_LINEAR ? 2 : 3;
    double wx[3], wy[3], dwx[3], dwy[3], wpx[3];
    int bx, by;
    const int nx = g->nx;
    const double inv_h = g->inv_h, h = g->h;
    shape_x(g, shape, axisym, xp[0], &bx, wx, dwx, wpx);
    shape_1d(shape, (xp[1] - g->oy) * inv_h, g->lp_g, &by, wy, dwy);
    const int plain = shape == SHAPE_GIMP && axisym; /* the hoop rate's own weights */
    double vr = 0.0;
    const double *row = g_node + ((ptrdiff_t)by * nx + bx) * G_NF;
    const ptrdiff_t stride = (ptrdiff_t)nx * G_NF;
    const double dx0 = g->ox + bx * h - xp[0], dy0 = g->oy + by * h - xp[1];
    /* pairs: (x, y) components of a node's velocity (slots 1, 2) and increment (3, 4) */
    v2d v = {0.0, 0.0}, d = {0.0, 0.0}, Lx = {0.0, 0.0}, Ly = {0.0, 0.0}, Bx = {0.0, 0.0},
        r = {0.0, 0.0};
    for (int a = 0; a < S; a++) {
        v2d u = {0.0, 0.0}, du = {0.0, 0.0}, e = {0.0, 0.0}, y = {0.0, 0.0};
        for (int b = 0; b < S; b++) {
            const double *n = row + b * stride + G_NF * a;
            const v2d n12 = *(const v2du *)(n + 1), n34 = *(const v2du *)(n + 3);
            u += wy[b] * n12;
            du += wy[b] * n34;
            e += dwy[b] * n12;
            if (affine && b > 0) y += (b * wy[b]) * n12;
        }
        if (plain) vr += wpx[a] * u[0];
        v += wx[a] * u;   /* sum N v_I */
        d += wx[a] * du;  /* sum N dv_I */
        Lx += dwx[a] * u; /* (dvx/dx, dvy/dx) h */
        Ly += wx[a] * e;  /* (dvx/dy, dvy/dy) h */
        if (affine) {
            Bx += (wx[a] * (dx0 + a * h)) * u;
            r += wx[a] * y;
        }
    }
    o->v[0] = v[0];
    o->v[1] = v[1];
    o->vr = plain ? vr : v[0];
    o->dv[0] = d[0];
    o->dv[1] = d[1];
    o->L[0] = Lx[0] * inv_h;
    o->L[1] = Ly[0] * inv_h;
    o->L[2] = Lx[1] * inv_h;
    o->L[3] = Ly[1] * inv_h;
    o->B[0] = Bx[0];
    o->B[1] = dy0 * v[0] + h * r[0];
    o->B[2] = Bx[1];
    o->B[3] = dy0 * v[1] + h * r[1];
}

/* CPDI1 (shape.h), corner by corner: with v_c = sum_I N_I(x_c) v_I the grid velocity at
 * corner c (its 2 x 2 linear stencil), v_p-sums = sum_c wc_c v_c and L_p = sum_c v_c (x) g_c
 * (the same for the increment dv); in r-z wc_c, g_c are the r-weighted ones (shape.h) and
 * the hoop rate's radial velocity is the plain average 1/4 sum_c v_c,r. FLIP: B is not used. */
MPM_HOT void gather_cpdi(const mpm_grid *g, const double *g_node, const double *xp, const double *F,
                         gathered *o, const int axisym)
{
    cpdi_corners c;
    cpdi_corners_of(g, xp, F, &c, axisym);
    const int nx = g->nx;
    v2d v = {0.0, 0.0}, d = {0.0, 0.0}, Lx = {0.0, 0.0}, Ly = {0.0, 0.0};
    double vr = 0.0;
    for (int k = 0; k < 4; k++) {
        v2d u = {0.0, 0.0}, du = {0.0, 0.0};
        for (int b = 0; b < 2; b++) {
            const double *n = g_node + ((ptrdiff_t)(c.by[k] + b) * nx + c.bx[k]) * G_NF;
            for (int a = 0; a < 2; a++, n += G_NF) {
                const double N = c.wx[k][a] * c.wy[k][b];
                u += N * *(const v2du *)(n + 1);
                du += N * *(const v2du *)(n + 3);
            }
        }
        if (axisym) {
            v += c.wc[k] * u;
            d += c.wc[k] * du;
            vr += u[0];
        } else {
            v += u;
            d += du;
        }
        Lx += c.gx[k] * u; /* (dvx/dx, dvy/dx) */
        Ly += c.gy[k] * u; /* (dvx/dy, dvy/dy) */
    }
    const double q = axisym ? 1.0 : 0.25; /* plane: wc = 1/4, applied once here */
    o->v[0] = q * v[0];
    o->v[1] = q * v[1];
    o->vr = axisym ? 0.25 * vr : o->v[0];
    o->dv[0] = q * d[0];
    o->dv[1] = q * d[1];
    o->L[0] = Lx[0];
    o->L[1] = Ly[0];
    o->L[2] = Lx[1];
    o->L[3] = Ly[1];
    for (int k = 0; k < 4; k++) o->B[k] = 0.0;
}

/* the gather of particle i: CPDI's from its corners, else the separable one (shape is a
 * compile-time constant in the USL variants) */
MPM_HOT void gather_particle(const mpm_grid *g, const double *g_node, const mpm_particles *p,
                             ptrdiff_t i, gathered *o, const int shape, const int axisym,
                             const int affine)
{
    if (shape == SHAPE_CPDI)
        gather_cpdi(g, g_node, p->x + 2 * i, p->F + P_F_COLS * i, o, axisym);
    else
        gather_separable(g, g_node, p->x + 2 * i, o, shape, axisym, affine);
}

/* The deformation gradient's update from the velocity gradient of this step (the same L, hoop
 * rate and dt as J's): F <- (I + dt L) F, F_tt <- (1 + dt v_r / r) F_tt; L and F are stored
 * xx, xy, yx, yy (row-major), F's fifth entry the hoop (or out-of-plane) stretch. */
MPM_HOT void deform_update(double *F, const double *L, double hoop_rate, double dt)
{
    const double a = 1.0 + dt * L[0], b = dt * L[1], c = dt * L[2], d = 1.0 + dt * L[3];
    const double f0 = F[0], f1 = F[1], f2 = F[2], f3 = F[3];
    F[0] = a * f0 + b * f2;
    F[1] = a * f1 + b * f3;
    F[2] = c * f0 + d * f2;
    F[3] = c * f1 + d * f3;
    F[4] *= 1.0 + dt * hoop_rate;
}

/* linear APIC's D_p / h^2 along one axis at grid coordinate gx: f (1 - f), floored at 1e-12 */
static inline double linear_d(double gx)
{
    const double f = gx - floor(gx);
    const double d = f * (1.0 - f);
    return d > 1e-12 ? d : 1e-12;
}
static inline double gx_new(const mpm_grid *g, double x)
{
    return (x - g->ox) * g->inv_h;
}
static inline double gy_new(const mpm_grid *g, double y)
{
    return (y - g->oy) * g->inv_h;
}

/* Everything after the gather: velocity, position, J, stress, the checks. Returns 0, or
 * STATUS_* for this particle. */
MPM_HOT int particle_update(const mpm_grid *g, const mpm_material *mat, mpm_particles *p,
                            ptrdiff_t i, const gathered *o, double dt, double flip,
                            const int axisym, const int affine, const int phase)
{
    double *xp = p->x + 2 * i, *vp = p->v + 2 * i;
    const double vx = o->v[0], vy = o->v[1];
    const double hoop_rate = axisym ? o->vr / xp[0] : 0.0;
    if (phase == G2P_REMAP_STRAIN) { /* the remapped velocity: L, J, stress (C is kept) */
    } else if (affine) {
        double *C = p->C + 4 * i;
        vp[0] = vx;
        vp[1] = vy;
        if (g->shape == SHAPE_QUADRATIC) {
            const double d_inv = 4.0 * g->inv_h * g->inv_h;
            C[0] = d_inv * o->B[0];
            C[1] = d_inv * o->B[1];
            C[2] = d_inv * o->B[2];
            C[3] = d_inv * o->B[3];
        } else { /* B_p D_p^-1 at the moved position (the header's linear APIC) */
            const double fx = linear_d(gx_new(g, xp[0] + dt * vx)) * g->h * g->h;
            const double fy = linear_d(gy_new(g, xp[1] + dt * vy)) * g->h * g->h;
            C[0] = o->B[0] / fx;
            C[1] = o->B[1] / fy;
            C[2] = o->B[2] / fx;
            C[3] = o->B[3] / fy;
        }
    } else {
        vp[0] = flip * (vp[0] + o->dv[0]) + (1.0 - flip) * vx;
        vp[1] = flip * (vp[1] + o->dv[1]) + (1.0 - flip) * vy;
    }
    if (phase != G2P_REMAP_STRAIN) {
        xp[0] += dt * vx;
        xp[1] += dt * vy;
    }
    const double *L = o->L;
    if (phase != G2P_REMAP_MOVE) {
        const double det = (1.0 + dt * L[0]) * (1.0 + dt * L[3]) - dt * dt * L[1] * L[2];
        p->J[i] *= det * (1.0 + dt * hoop_rate);
        if (p->F) deform_update(p->F + P_F_COLS * i, L, hoop_rate, dt);
        const double rho = p->mass[i] / (p->J[i] * p->vol0[i]);
        stress_update_inline(mat, p->stress + 4 * i, L, hoop_rate, rho, dt, p->g ? p->g + i : NULL,
                             p->dmu ? p->dmu[i] : 0.0);
    }
    const double *s = p->stress + 4 * i;
    /* one sum carries any NaN or infinity of its terms */
    const double all = vp[0] + vp[1] + p->J[i] + s[0] + s[1] + s[2] + s[3];
    if (!isfinite(all) || !(p->J[i] > 0.0)) return STATUS_NONFINITE;
    /* the support at the new place (CPDI: the corners of the new domain; det F <= 0 is
     * STATUS_NONFINITE, shape.h) */
    return support_status(g, xp, p->F ? p->F + P_F_COLS * i : NULL);
}

/* particle i's update from its gathered sums; its failure, if it is the range's first, goes
 * to *status / *bad, and its new position into the bounds b = (x min, x max, y min, y max) */
MPM_HOT void finish_particle(const mpm_grid *g, const mpm_material *mat, mpm_particles *p,
                             ptrdiff_t i, const gathered *o, double dt, double flip, int *status,
                             ptrdiff_t *bad, double b[4], const int axisym, const int affine,
                             const int phase)
{
    const int st = particle_update(g, mat, p, i, o, dt, flip, axisym, affine, phase);
    if (st != STATUS_OK && *status == STATUS_OK) {
        *status = st;
        *bad = i;
    }
    support_extent(g, p->x + 2 * i, p->F ? p->F + P_F_COLS * i : NULL, b);
}

/* the particles lo_i .. hi_i - 1; *box becomes the support box of their new positions */
MPM_HOT int g2p_range(const mpm_grid *g, const mpm_material *mat, mpm_particles *p,
                      const double *g_node, double dt, double flip, ptrdiff_t lo_i, ptrdiff_t hi_i,
                      ptrdiff_t *bad, mpm_box *box, const int shape, const int axisym,
                      const int affine, const int phase)
{
    int status = STATUS_OK;
    double b[4] = {1e300, -1e300, 1e300, -1e300};
    /* two particles per iteration: their gathers are independent, and side by side they
     * give the out-of-order core work to overlap with each other's dependent chains */
    ptrdiff_t i = lo_i;
    for (; i + 1 < hi_i; i += 2) {
        gathered o0, o1;
        gather_particle(g, g_node, p, i, &o0, shape, axisym, affine);
        gather_particle(g, g_node, p, i + 1, &o1, shape, axisym, affine);
        finish_particle(g, mat, p, i, &o0, dt, flip, &status, bad, b, axisym, affine, phase);
        finish_particle(g, mat, p, i + 1, &o1, dt, flip, &status, bad, b, axisym, affine, phase);
    }
    if (i < hi_i) {
        gathered o;
        gather_particle(g, g_node, p, i, &o, shape, axisym, affine);
        finish_particle(g, mat, p, i, &o, dt, flip, &status, bad, b, axisym, affine, phase);
    }
    *box = status != STATUS_OK ? box_full(g) : support_box(g, b[0], b[1], b[2], b[3]);
    return status;
}

// clang-format off
#define G2P_VARIANT(suffix, shape, axisym, affine)                                            \
    static int g2p_##suffix(const mpm_grid *g, const mpm_material *m, mpm_particles *p,        \
                            const double *gn, double dt, double flip, ptrdiff_t lo,            \
                            ptrdiff_t hi, ptrdiff_t *bad, mpm_box *box, int phase)             \
    { return g2p_range(g, m, p, gn, dt, flip, lo, hi, bad, box, shape, axisym, affine, phase); }
MPM_VARIANTS(G2P_VARIANT)

typedef int (*g2p_fn)(const mpm_grid *, const mpm_material *, mpm_particles *, const double *,
                      double, double, ptrdiff_t, ptrdiff_t, ptrdiff_t *, mpm_box *, int);
#define G2P_NAME(suffix, shape, axisym, affine) g2p_##suffix,
static const g2p_fn g2p_variants[MPM_N_VARIANTS] = {MPM_VARIANTS(G2P_NAME)};
// clang-format on

/* The gather deals out the blocks of the tiles (mpm.h). The particles of one tile cost
 * unequal work (those that are stress-free skip the return map), so with one static share
 * per thread the faster thread waited at the next barrier (libgomp held 13.6 % of a
 * two-thread run at 1e4 particles). Each thread takes the blocks of its own tile in order,
 * then helps with the others' remaining blocks; a particle's update does not depend on who
 * does it, so the results are the same whatever the schedule. */
int mpm_g2p_boxed(const mpm_grid *g, const mpm_material *mat, mpm_particles *p,
                  const double *g_node, double dt, double flip, int threads, ptrdiff_t *bad,
                  mpm_box *tbox, mpm_box *bbox, int phase)
{
    const g2p_fn fn = g2p_variants[mpm_variant(g)];
    const int nt = threads > 0 ? threads : 1;
    int status = STATUS_OK;
    ptrdiff_t first_bad = p->n;
    if (nt == 1) {
        status = fn(g, mat, p, g_node, dt, flip, 0, p->n, &first_bad, &tbox[0], phase);
        *bad = status == STATUS_OK ? -1 : first_bad;
        return status;
    }
    int taken[256]; /* blocks of tile t handed out so far */
    for (int t = 0; t < nt; t++) taken[t] = 0;
#pragma omp parallel num_threads(nt)
    {
#pragma omp for schedule(static)
        for (int me = 0; me < nt; me++) {
            for (int k = 0; k < nt; k++) {
                const int t = (me + k) % nt;
                for (;;) {
                    int c;
#pragma omp atomic capture
                    c = taken[t]++;
                    if (c >= MPM_BLOCKS) break;
                    const int b = t * MPM_BLOCKS + c;
                    ptrdiff_t first = -1;
                    const int st = fn(g, mat, p, g_node, dt, flip, block_start(p->n, b, nt),
                                      block_start(p->n, b + 1, nt), &first, &bbox[b], phase);
                    if (st != STATUS_OK) {
#pragma omp critical(mpm_g2p_bad)
                        {
                            if (first < first_bad) {
                                first_bad = first;
                                status = st;
                            }
                        }
                    }
                }
            }
        }
    }
    for (int t = 0; t < nt; t++) tbox[t] = tile_box(bbox, t);
    *bad = status == STATUS_OK ? -1 : first_bad;
    return status;
}

int mpm_g2p(const mpm_grid *g, const mpm_material *mat, const mpm_bc *bc, mpm_particles *p,
            const double *g_node, double dt, double flip, int threads, ptrdiff_t *bad, int phase)
{
    (void)bc;
    mpm_box tbox[256], bbox[256 * MPM_BLOCKS];
    const int nt = threads < 1 ? 1 : threads > 256 ? 256 : threads;
    return mpm_g2p_boxed(g, mat, p, g_node, dt, flip, nt, bad, tbox, bbox, phase);
}

/* ---- the split passes of the MUSL and USF step orders (step.c) -------------------------
 * USL above does the whole particle update in one gather. MUSL and USF gather twice a
 * step, each time doing part of it (phase bits, mpm.h):
 *   G2P_VELOCITY  v_p (the FLIP/PIC blend, or APIC's v_p and C_p) from this grid
 *   G2P_STRESS    J_p and the stress from L_p of this grid
 *   G2P_MOVE      x_p <- x_p + dt v_pic
 * The formulas are those of particle_update, applied in the same order (velocity, move,
 * J and stress); USL is the three bits at once. The shape is a run-time value here (the
 * USL kernel is the specialised fast path); a particle's update depends on no other, so
 * the static split over threads gives the same result on any thread count. */
static int phase_update(const mpm_grid *g, const mpm_material *mat, mpm_particles *p, ptrdiff_t i,
                        const gathered *o, double dt, double flip, int phase)
{
    double *xp = p->x + 2 * i, *vp = p->v + 2 * i, *s = p->stress + 4 * i;
    const int affine = g->transfer == TRANSFER_APIC;
    const double vx = o->v[0], vy = o->v[1];
    const double hoop_rate = g->geometry == GEOM_AXISYM ? o->vr / xp[0] : 0.0;
    const int affine_linear = affine && g->shape == SHAPE_LINEAR;
    if (phase & G2P_VELOCITY) {
        if (affine) {
            double *C = p->C + 4 * i;
            const double d_inv = 4.0 * g->inv_h * g->inv_h;
            vp[0] = vx;
            vp[1] = vy;
            /* linear: B_p here, divided by D_p at the moved position in the G2P_MOVE pass */
            for (int k = 0; k < 4; k++) C[k] = affine_linear ? o->B[k] : d_inv * o->B[k];
        } else {
            vp[0] = flip * (vp[0] + o->dv[0]) + (1.0 - flip) * vx;
            vp[1] = flip * (vp[1] + o->dv[1]) + (1.0 - flip) * vy;
        }
    }
    if (phase & G2P_MOVE) {
        xp[0] += dt * vx;
        xp[1] += dt * vy;
        if (affine_linear) { /* C holds B_p (G2P_VELOCITY): B_p D_p^-1 at the new position */
            double *C = p->C + 4 * i;
            const double fx = linear_d(gx_new(g, xp[0])) * g->h * g->h;
            const double fy = linear_d(gy_new(g, xp[1])) * g->h * g->h;
            C[0] /= fx;
            C[1] /= fy;
            C[2] /= fx;
            C[3] /= fy;
        }
    }
    if (phase & G2P_STRESS) {
        const double *L = o->L;
        const double det = (1.0 + dt * L[0]) * (1.0 + dt * L[3]) - dt * dt * L[1] * L[2];
        p->J[i] *= det * (1.0 + dt * hoop_rate);
        if (p->F) deform_update(p->F + P_F_COLS * i, L, hoop_rate, dt);
        const double rho = p->mass[i] / (p->J[i] * p->vol0[i]);
        stress_update_inline(mat, s, L, hoop_rate, rho, dt, p->g ? p->g + i : NULL,
                             p->dmu ? p->dmu[i] : 0.0);
    }
    const double all = vp[0] + vp[1] + p->J[i] + s[0] + s[1] + s[2] + s[3];
    if (!isfinite(all) || !(p->J[i] > 0.0)) return STATUS_NONFINITE;
    /* a move, or (CPDI) a new F, changes the support */
    if ((phase & G2P_MOVE) || (g->shape == SHAPE_CPDI && (phase & G2P_STRESS)))
        return support_status(g, xp, p->F ? p->F + P_F_COLS * i : NULL);
    return STATUS_OK;
}

/* the gather with the shape a run-time value (the split passes and XPIC's gather; the USL
 * kernel takes it as a compile-time constant) */
static inline void gather_runtime(const mpm_grid *g, const double *g_node, const mpm_particles *p,
                                  ptrdiff_t i, gathered *o, int axisym, int affine)
{
    if (g->shape == SHAPE_CPDI)
        gather_particle(g, g_node, p, i, o, SHAPE_CPDI, axisym, 0);
    else if (g->shape == SHAPE_QUADRATIC)
        gather_separable(g, g_node, p->x + 2 * i, o, SHAPE_QUADRATIC, axisym, affine);
    else if (g->shape == SHAPE_GIMP)
        gather_separable(g, g_node, p->x + 2 * i, o, SHAPE_GIMP, axisym, affine);
    else
        gather_separable(g, g_node, p->x + 2 * i, o, SHAPE_LINEAR, axisym, affine);
}

int mpm_g2p_phase(const mpm_grid *g, const mpm_material *mat, mpm_particles *p,
                  const double *g_node, double dt, double flip, int phase, int threads,
                  ptrdiff_t *bad)
{
    const int nt = threads > 0 ? threads : 1;
    const int affine = g->transfer == TRANSFER_APIC;
    const int axisym = g->geometry == GEOM_AXISYM;
    ptrdiff_t first_bad = p->n;
    int status = STATUS_OK;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (ptrdiff_t i = 0; i < p->n; i++) {
        gathered o;
        gather_runtime(g, g_node, p, i, &o, axisym, affine);
        const int st = phase_update(g, mat, p, i, &o, dt, flip, phase);
        if (st != STATUS_OK) {
#pragma omp critical(mpm_g2p_phase_bad)
            {
                if (i < first_bad) {
                    first_bad = i;
                    status = st;
                }
            }
        }
    }
    *bad = status == STATUS_OK ? -1 : first_bad;
    return status;
}

/* XPIC's gather (xpic.c): out[2 i + c] = sum_I N_Ip u_I,c with u the velocity slots 1, 2 of
 * g_node: the v_pic of mpm_g2p without the update; the particles are not changed. */
void mpm_gather_velocity(const mpm_grid *g, const double *g_node, const mpm_particles *p,
                         double *out, int threads)
{
    const int nt = threads > 0 ? threads : 1;
    const int axisym = g->geometry == GEOM_AXISYM;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (ptrdiff_t i = 0; i < p->n; i++) {
        gathered o;
        gather_runtime(g, g_node, p, i, &o, axisym, 0);
        out[2 * i] = o.v[0];
        out[2 * i + 1] = o.v[1];
    }
}
