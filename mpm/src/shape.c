/* shape.c -- weights of every particle, for tests and diagnostics. */
#include "mpm.h"
#include "shape.h"

/* p_base (n,2) first node index per direction; p_w, p_dw (n,2,3) 1D weights and
 * derivatives [1/m]; unused slots (linear) are zero. Axisymmetric uGIMP gives the r-weighted
 * weights and gradients in x (shape.h), those of the mass, momentum and stress-gradient terms. */
void mpm_shape_weights(const mpm_grid *g, const double *p_x, ptrdiff_t n, int *p_base, double *p_w,
                       double *p_dw)
{
    for (ptrdiff_t i = 0; i < n; i++) {
        for (int d = 0; d < 2; d++) {
            double origin = d == 0 ? g->ox : g->oy;
            double *w = p_w + 6 * i + 3 * d, *dw = p_dw + 6 * i + 3 * d;
            double wp[3];
            if (d == 0)
                shape_x(g, g->shape, g->geometry == GEOM_AXISYM, p_x[2 * i], &p_base[2 * i], w, dw,
                        wp);
            else
                shape_1d(g->shape, (p_x[2 * i + 1] - origin) * g->inv_h, g->lp_g,
                         &p_base[2 * i + 1], w, dw);
            for (int k = 0; k < 3; k++) dw[k] *= g->inv_h;
        }
    }
}

/* CPDI1 (shape.h), corner by corner: entry 4 c + 2 b + a of particle i is node (bx_c + a,
 * by_c + b) of corner c, p_node its flat index j nx + i, p_w its share N_I(x_c) / 4 of S_Ip
 * and p_dw (x, y) its share N_I(x_c) g_c of grad S_Ip [1/m]; a node that several corners
 * reach appears once per corner (the weights are the sums over its entries). */
void mpm_cpdi_weights(const mpm_grid *g, const double *p_x, const double *p_F, ptrdiff_t n,
                      ptrdiff_t *p_node, double *p_w, double *p_dw)
{
    for (ptrdiff_t i = 0; i < n; i++) {
        cpdi_corners c;
        cpdi_corners_of(g, p_x + 2 * i, p_F + P_F_COLS * i, &c, g->geometry == GEOM_AXISYM);
        for (int k = 0; k < 4; k++)
            for (int b = 0; b < 2; b++)
                for (int a = 0; a < 2; a++) {
                    const ptrdiff_t e = 16 * i + 4 * k + 2 * b + a;
                    const double N = c.wx[k][a] * c.wy[k][b];
                    p_node[e] = (ptrdiff_t)(c.by[k] + b) * g->nx + c.bx[k] + a;
                    p_w[e] = c.wc[k] * N;
                    p_dw[2 * e] = N * c.gx[k];
                    p_dw[2 * e + 1] = N * c.gy[k];
                }
    }
}
