/*
 * depth.c -- the layer-depth friction (constitutive.h 9.). Pouliquen (1999) measured that a
 * layer of depth h on a rough incline stops at tan theta_stop(h) = tan_1 + (tan_2 - tan_1)
 * exp(-h / (L d)): thin layers are stronger than the bulk friction tan_1 = mu_s. With
 * m->depth_friction each particle's friction is raised by df_rise exp(-h / df_len), h the
 * depth of the material at the particle's place: the top of its cell column (the highest
 * particle whose x lies in the column, plus half a particle spacing) above the base. A layer
 * of uniform depth h then stops where the grains' layers do, whatever the grid.
 *
 * Every step, before the stress update: the column tops by a per-thread maximum (top holds
 * nt x (nx - 1) doubles), then each particle's shift into p->dmu.
 */
#include <math.h>
#include "mpm.h"

/* the cell column of x, clamped to the grid's nc columns */
static inline int column_of(const mpm_grid *g, double x, int nc)
{
    const int c = (int)floor((x - g->ox) * g->inv_h);
    return c < 0 ? 0 : (c >= nc ? nc - 1 : c);
}

void mpm_depth_friction(const mpm_grid *g, const mpm_material *m, const mpm_bc *bc,
                        mpm_particles *p, double *top, int nt)
{
    const int nc = g->nx - 1; /* cell columns */
    const ptrdiff_t n = p->n;
    /* one tile of the particles per thread, each with its own row of tops */
#pragma omp parallel for num_threads(nt) schedule(static)
    for (int t = 0; t < nt; t++) {
        double *mine = top + (size_t)t * (size_t)nc;
        for (int c = 0; c < nc; c++) mine[c] = -INFINITY;
        const ptrdiff_t i0 = n * t / nt, i1 = n * (t + 1) / nt;
        for (ptrdiff_t i = i0; i < i1; i++) {
            const int c = column_of(g, p->x[2 * i], nc);
            if (p->x[2 * i + 1] > mine[c]) mine[c] = p->x[2 * i + 1];
        }
    }
    for (int t = 1; t < nt; t++)
        for (int c = 0; c < nc; c++)
            if (top[(size_t)t * nc + c] > top[c]) top[c] = top[(size_t)t * nc + c];
    const double inv_len = 1.0 / m->df_len, base = bc->y_lo - m->df_half;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (ptrdiff_t i = 0; i < n; i++) {
        p->dmu[i] = m->df_rise * exp(-(top[column_of(g, p->x[2 * i], nc)] - base) * inv_len);
    }
}
