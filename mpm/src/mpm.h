/*
 * mpm.h -- shared types of the plain-C MPM kernels (no Python.h here).
 *
 * Layout and units (SI throughout):
 *   particles (structure of arrays, n particles):
 *     p_x      (n,2)  position [m], x = runout direction (or r), y = up
 *     p_v      (n,2)  velocity [m/s]
 *     p_stress (n,4)  Cauchy stress [Pa]: xx, yy, xy, zz (zz = out of plane, or hoop theta-theta)
 *     p_mass   (n,)   mass [kg per m of thickness (plane) or per radian (axisym)]
 *     p_vol0   (n,)   initial volume [m^2 (plane) or m^3 per radian (axisym)]
 *     p_J      (n,)   det F, the volume ratio V / V0
 *     p_C      (n,4)  APIC affine velocity matrix [1/s]: xx, xy, yx, yy (zero under FLIP)
 *     p_F      (n,5)  deformation gradient: in-plane xx, xy, yx, yy (F_xy = dx/dX_y) and the
 *                     out-of-plane / hoop stretch tt (1 in plane strain); identity at the
 *                     start. Optional: NULL when the caller does not track it.
 *   grid (nodes i = 0..nx-1 along x, j = 0..ny-1 along y, node index k = j * nx + i):
 *     g_node   (nx*ny, G_NF) interleaved per node: mass, momentum x, y, force x, y (internal
 *              plus gravity).
 *              After the grid update slots 1,2 hold the new velocity and 3,4 its increment.
 */
#ifndef MPM_H
#define MPM_H

#include <stddef.h>

/* the hot-loop helpers are specialised by constant arguments: they must be inlined (GCC
 * stopped inlining the particle update once there were eight variants, at 25 % of the speed) */
#define MPM_HOT static inline __attribute__((always_inline))
/* two doubles as one vector (GCC/Clang vector extensions); v2du may sit at any 8-byte
 * boundary (a grid node is 5 doubles, so its slot pairs are not 16-byte aligned) */
typedef double v2d __attribute__((vector_size(16)));

/* The hot loops come in one specialised copy per (shape, geometry, transfer): X(suffix,
 * shape, axisym, apic) for each, in the order of mpm_variant's index. */
// clang-format off
#define MPM_VARIANTS(X)                                                                    \
    X(l_plane_flip, SHAPE_LINEAR, 0, 0) X(l_plane_apic, SHAPE_LINEAR, 0, 1)                \
    X(l_axi_flip, SHAPE_LINEAR, 1, 0) X(l_axi_apic, SHAPE_LINEAR, 1, 1)                    \
    X(q_plane_flip, SHAPE_QUADRATIC, 0, 0) X(q_plane_apic, SHAPE_QUADRATIC, 0, 1)          \
    X(q_axi_flip, SHAPE_QUADRATIC, 1, 0) X(q_axi_apic, SHAPE_QUADRATIC, 1, 1)              \
    X(g_plane_flip, SHAPE_GIMP, 0, 0) X(g_plane_apic, SHAPE_GIMP, 0, 1)                    \
    X(g_axi_flip, SHAPE_GIMP, 1, 0) X(g_axi_apic, SHAPE_GIMP, 1, 1)                        \
    X(c_plane_flip, SHAPE_CPDI, 0, 0)                                                      \
    X(c_axi_flip, SHAPE_CPDI, 1, 0) /* CPDI1: FLIP only (_core_module.c) */
// clang-format on
#define MPM_N_VARIANTS 14 /* the entries of MPM_VARIANTS */
typedef double v2du __attribute__((vector_size(16), aligned(8)));

#define G_NF 5 /* doubles per grid node */

/* Every integer code the settings dict and the kernels share, written once: X(name, value).
 * The enums below are made from these lists and _core_module.c exports each name as a
 * constant of mpm._core, which is where the Python side reads them (mpm/materials.py,
 * grid.py, solver.py, _reference.py). A new code is one entry here. */
// clang-format off
#define MPM_SHAPE_CODES(X) X(SHAPE_LINEAR, 0) X(SHAPE_QUADRATIC, 1) X(SHAPE_GIMP, 2) X(SHAPE_CPDI, 3)
#define MPM_GEOMETRY_CODES(X) X(GEOM_PLANE, 0) X(GEOM_AXISYM, 1)
#define MPM_MODEL_CODES(X) X(MODEL_ELASTIC, 0) X(MODEL_MU_I, 1) X(MODEL_DRUCKER_PRAGER, 2) \
    X(MODEL_NONLOCAL, 3)
#define MPM_BASE_CODES(X) X(BASE_NO_SLIP, 0) X(BASE_COULOMB, 1) X(BASE_FREE_SLIP, 2)
#define MPM_TRANSFER_CODES(X) X(TRANSFER_FLIP, 0) X(TRANSFER_APIC, 1)
#define MPM_PRESSURE_CODES(X) X(PRESSURE_PARTICLE, 0) X(PRESSURE_LINEAR, 1)
#define MPM_ORDER_CODES(X) X(ORDER_USL, 0) X(ORDER_MUSL, 1) X(ORDER_USF, 2)   /* step.c */
#define MPM_YIELD_SHAPE_CODES(X) X(YIELD_SHAPE_CIRCLE, 0) X(YIELD_SHAPE_MOHR_COULOMB, 1)
#define MPM_NL_FORM_CODES(X) X(NL_FORM_STEADY, 0) X(NL_FORM_DYNAMIC, 1)   /* fluidity.h */
#define MPM_OBSTACLE_CODES(X)                                                              \
    X(OBSTACLE_FRICTIONLESS, 0) X(OBSTACLE_COULOMB, 1) X(OBSTACLE_NO_SLIP, 2) /* obstacle.c */
#define MPM_STATUS_CODES(X)                                                                \
    X(STATUS_OK, 0) X(STATUS_LEFT_GRID, 1) X(STATUS_NONFINITE, 2) X(STATUS_NO_MEMORY, 3)   \
    X(CLOUD_TOO_SPREAD, 4)
#define MPM_ALL_CODES(X)                                                                   \
    MPM_SHAPE_CODES(X) MPM_GEOMETRY_CODES(X) MPM_MODEL_CODES(X) MPM_BASE_CODES(X)          \
    MPM_TRANSFER_CODES(X) MPM_PRESSURE_CODES(X) MPM_STATUS_CODES(X) MPM_ORDER_CODES(X) \
    MPM_OBSTACLE_CODES(X) MPM_YIELD_SHAPE_CODES(X) MPM_NL_FORM_CODES(X)
#define MPM_ENUM_ENTRY(name, value) name = value,
enum { MPM_ALL_CODES(MPM_ENUM_ENTRY) };
// clang-format on

typedef struct {
    int shape;       /* SHAPE_* */
    int geometry;    /* GEOM_* */
    int transfer;    /* TRANSFER_*: FLIP/PIC blend or APIC */
    int nx, ny;      /* nodes per direction */
    double h, inv_h; /* node spacing [m] and its inverse */
    double ox, oy;   /* position of node (0, 0) [m] */
    double lp_g;     /* SHAPE_GIMP: the particle half-width l_p / h, in (0, 1/2]; SHAPE_CPDI:
                      * the half-width of the undeformed particle domain, > 0 (shape.h) */
    /* SHAPE_CPDI: the largest aspect ratio of a particle domain, >= 1 (INFINITY: unbounded
     * CPDI1; cpdi_domain, shape.h) */
    double cpdi_aspect;
} mpm_grid;

typedef struct {
    int model;             /* MODEL_* */
    double G, lam;         /* shear modulus, Lame lambda [Pa] */
    double rho_c;          /* critical density [kg/m^3] (mu_i): stress-free below */
    double mu_s, mu_2, xi; /* mu(I) parameters; xi = I0 / (d sqrt(rho_s)) [m^0.5 kg^-0.5] */
    double mu_dp, c_dp;    /* Drucker-Prager friction coefficient and cohesion [Pa] */
    int yield_shape;       /* YIELD_SHAPE_*: the deviatoric section of the yield surface
                            * (constitutive.h, lode_factor) */
    double nl_k;           /* nonlocal (MODEL_NONLOCAL): A^2 d^2 [m^2] (fluidity.h) */
    double nl_tol;         /* its solve's stop test (fluidity.c; 0: FLUIDITY_TOL) */
    int nl_maxit;          /* its solve's most CG iterations a step (0: FLUIDITY_MAXIT) */
    int nl_form;           /* NL_FORM_*: the steady or the dynamic equation (fluidity.h) */
    int nl_zero_j;         /* the node row held at g = 0 (a no-slip base under NL_FORM_DYNAMIC);
                            * -1: none (n . grad g = 0 on every boundary) */
    int hysteretic;        /* mu(I) with a starting friction (constitutive.h 7.; 0: off) */
    double mu_start;       /* the friction a particle at rest must exceed to flow (hysteretic) */
    double mu_floor;       /* the lowest friction of a flowing particle, >= mu_s (hysteretic) */
    /* the dilatant mu(I) (constitutive.h 8.; dilatant 0: off): mu = mu(I) + K (phi - phi_eq(I))
     * and tan psi = K (phi - phi_eq(I)), phi_eq(I) = phi_c - b I, phi = rho / rho_s */
    int dilatant;
    double dil_k;        /* K, the dilatancy coefficient */
    double dil_phi_c;    /* phi_c, the steady volume fraction at I -> 0 */
    double dil_b;        /* b, the slope of phi_eq(I) */
    double dil_rho_s;    /* rho_s, the grain density [kg/m^3] */
    double dil_i0;       /* I_0 = xi d sqrt(rho_s), so that I = I_0 gdot / (xi sqrt(p)) */
    double dil_rho_free; /* stress-free below this density [kg/m^3] (replaces rho_c) */
    int dil_state;       /* 1: phi is the particle's state p->g (a memory of the packing that
                          * relaxes as the law's dilation would; the continuum stays
                          * isochoric); 0: phi = rho / rho_s, the plastic flow dilates */
    int dil_contracts;   /* 1: a packing looser than phi_eq(I) is weaker and compacts (Roux &
                          * Radjai); 0: only a denser one departs from mu(I) */
    /* the layer-depth friction (constitutive.h 9., depth.c; depth_friction 0: off): mu(I) +
     * df_rise exp(-h / df_len), h the material's depth above the base at the particle's x */
    int depth_friction;
    double df_rise; /* tan_2 - tan_1 of Pouliquen's h_stop law */
    double df_len;  /* L d [m] */
    int df_floor;   /* 0: mu(I) + dmu; 1: max(mu(I), mu_s + dmu) */
    double df_half; /* half a particle spacing [m]: the top of a column is its highest
                     * particle plus this */
} mpm_material;

typedef struct {
    int base;             /* BASE_* */
    double base_mu;       /* Coulomb friction coefficient of the base */
    double x_lo, x_hi;    /* symmetry wall / axis, right domain edge [m] */
    double y_lo, y_hi;    /* base, top domain edge [m] */
    double gate_x;        /* gate wall position [m]; +inf when released */
    double gate_y;        /* bottom of the gate now [m] (-inf: closed to the base) */
    double gate_speed;    /* lifting speed of the gate [m/s] (0: it stays) */
    double gravity;       /* acceleration along -y [m/s^2] */
    double damping;       /* viscous grid damping rate [1/s] (0 for collapse runs) */
    double local_damping; /* Cundall's local non-viscous damping alpha in [0, 1) (0: none;
                           * the settle phase before release, never the collapse) */
    int linear_walls;     /* 1: the one-sided walls (end wall, top, closed gate, a slip base)
                           * hold the normal component at 0 whatever its sign, the linear
                           * constraint of XPIC's residual projections (xpic.c; the obstacle's
                           * face stays one-sided); 0: as walls */
    /* the rigid obstacle (obstacle.c): face at x = obstacle_x (+inf: none), top at
     * y = obstacle_top (+inf: full height), face friction OBSTACLE_* with coefficient
     * obstacle_mu; obstacle_impulse (NULL: not kept) accumulates, over the updates with
     * dt > 0, the impulse the obstacle takes [N s per metre or per radian]: normal (+x),
     * tangential on the face (+y) and vertical on its top (+y) */
    double obstacle_x, obstacle_top, obstacle_mu;
    int obstacle_friction;
    double *obstacle_impulse;
} mpm_bc;

typedef struct {
    ptrdiff_t n;
    double *x, *v, *stress, *mass, *vol0, *J, *C;
    double *F;   /* (n, 5) or NULL (g2p.c: F_{n+1} = (I + dt L) F_n, as J) */
    double *g;   /* granular fluidity [1/s] (MODEL_NONLOCAL; NULL for the other models) */
    double *dmu; /* the layer-depth friction of each particle (depth.c; NULL: none), the
                  * step loop's scratch, refilled every step */
} mpm_particles;
#define P_F_COLS 5 /* doubles of p_F per particle */

/* A rectangle of grid nodes, i0 <= i < i1 and j0 <= j < j1 (empty when i0 >= i1). The step
 * loop touches only the nodes of the particles' supports (the active box), not the whole
 * grid: a column on a long runway covers a fifth of it. */
typedef struct {
    int i0, i1, j0, j1;
} mpm_box;

/* index of the grid's variant in MPM_VARIANTS */
static inline int mpm_variant(const mpm_grid *g)
{
    if (g->shape == SHAPE_CPDI) return 12 + (g->geometry == GEOM_AXISYM); /* FLIP only */
    const int s = g->shape == SHAPE_QUADRATIC ? 1 : g->shape == SHAPE_GIMP ? 2 : 0;
    return 4 * s + 2 * (g->geometry == GEOM_AXISYM) + (g->transfer == TRANSFER_APIC);
}

static inline mpm_box box_empty(void)
{
    return (mpm_box){1 << 30, -(1 << 30), 1 << 30, -(1 << 30)};
}
static inline mpm_box box_full(const mpm_grid *g)
{
    return (mpm_box){0, g->nx, 0, g->ny};
}
static inline mpm_box box_union(mpm_box a, mpm_box b)
{
    return (mpm_box){a.i0 < b.i0 ? a.i0 : b.i0, a.i1 > b.i1 ? a.i1 : b.i1,
                     a.j0 < b.j0 ? a.j0 : b.j0, a.j1 > b.j1 ? a.j1 : b.j1};
}
static inline int box_is_empty(mpm_box b)
{
    return b.i0 >= b.i1 || b.j0 >= b.j1;
}

/* Tiles and blocks of the particles (in their sorted order). Thread t's tile is the
 * particles n t / T .. n (t + 1) / T, cut into MPM_BLOCKS blocks of equal count: block b
 * (of MPM_BLOCKS T) is the share (b % MPM_BLOCKS) / MPM_BLOCKS of tile b / MPM_BLOCKS. The
 * gather deals out blocks; the parallel scatter, bands of consecutive blocks. */
#define MPM_BLOCKS 16
static inline ptrdiff_t tile_start(ptrdiff_t n, int t, int nt)
{
    return n * t / nt;
}
static inline ptrdiff_t block_start(ptrdiff_t n, int b, int nt)
{
    const int t = b / MPM_BLOCKS;
    const ptrdiff_t lo = tile_start(n, t, nt), len = tile_start(n, t + 1, nt) - lo;
    return lo + len * (b % MPM_BLOCKS) / MPM_BLOCKS;
}
/* the box of tile t: the union of its blocks' boxes */
static inline mpm_box tile_box(const mpm_box *bbox, int t)
{
    mpm_box u = box_empty();
    for (int b = t * MPM_BLOCKS; b < (t + 1) * MPM_BLOCKS; b++) u = box_union(u, bbox[b]);
    return u;
}

/* shape.c: weights of every particle (tests and diagnostics; the hot loops inline shape.h) */
void mpm_shape_weights(const mpm_grid *g, const double *p_x, ptrdiff_t n, int *p_base, double *p_w,
                       double *p_dw);

/* shape.c: CPDI1's weights of every particle, corner by corner: p_node (n,16) flat node
 * indices, p_w (n,16) shares of S_Ip, p_dw (n,16,2) shares of grad S_Ip [1/m] (shape.h) */
void mpm_cpdi_weights(const mpm_grid *g, const double *p_x, const double *p_F, ptrdiff_t n,
                      ptrdiff_t *p_node, double *p_w, double *p_dw);

/* p2g.c: scatter mass, momentum, internal force and gravity; g_work holds (threads-1)
 * private grids. mpm_p2g clears and fills the whole grid; mpm_p2g_boxed clears only `clear`,
 * and thread t's tile has its supports inside tbox[t]. The particles scatter into g_node
 * itself, in bands of two colours, when bbox (the boxes of the MPM_BLOCKS T blocks, or NULL)
 * lets them, else tile by tile into private grids summed over `region` (which holds every
 * tbox). */
void mpm_p2g(const mpm_grid *g, const mpm_particles *p, double gravity, double *g_node,
             double *g_work, int threads);
void mpm_p2g_boxed(const mpm_grid *g, const mpm_particles *p, double gravity, double *g_node,
                   double *g_work, int threads, mpm_box clear, mpm_box region, const mpm_box *tbox,
                   const mpm_box *bbox);

/* p2g.c: the scatter mpm_p2g_boxed takes: the blocks per band of the two-colour scatter (1,
 * 2, 4 or 8), or 0 for the private grids (one thread, no block boxes, small tiles, or no
 * band size that keeps the bands of a colour apart) */
int mpm_p2g_bands(const mpm_particles *p, int threads, const mpm_box *bbox);

/* boxes.c: bbox[b] = the support box of block b (MPM_BLOCKS threads entries) and tbox[t]
 * that of thread t's tile (threads >= 1 entries) */
void mpm_particle_boxes(const mpm_grid *g, const mpm_particles *p, int threads, mpm_box *tbox,
                        mpm_box *bbox);
/* boxes.c: STATUS_OK, or STATUS_LEFT_GRID / STATUS_NONFINITE and *bad for the first
 * particle whose support is not on the grid */
int mpm_check_inside(const mpm_grid *g, const mpm_particles *p, ptrdiff_t *bad);

/* grid.c: new nodal velocity with gravity, damping and the boundary conditions, on the
 * whole grid or (boxed) on the region only; every node outside it must be zero */
double mpm_grid_kinetic_energy(const mpm_grid *g, const mpm_bc *bc, const double *g_node, mpm_box r,
                               int threads);
void mpm_grid_update(const mpm_grid *g, const mpm_bc *bc, double *g_node, double dt, int threads);
void mpm_grid_update_boxed(const mpm_grid *g, const mpm_bc *bc, double *g_node, double dt,
                           int threads, mpm_box region);
/* grid.c: the box grown by the mirror images of its nodes (the ghosts that grid_update
 * folds and fills), clipped to the grid */
mpm_box mpm_region_with_mirrors(const mpm_grid *g, const mpm_bc *bc, mpm_box b);

/* obstacle.c: the obstacle's constraint on the updated velocity v (x, y) of node (i, j), and
 * the impulse it takes added to impulse[3] (normal, face tangential, top vertical) */
void mpm_obstacle_node(const mpm_grid *g, const mpm_bc *bc, const double *g_node, int i, int j,
                       double *v, double impulse[3]);

/* constitutive.c: stress update of one particle from its velocity gradient; g its state
 * under the hysteretic mu(I) or the dilatant one's packing state (constitutive.h 7., 8.;
 * NULL otherwise), dmu its layer-depth friction (9.; 0 without it) */
void mpm_stress_update(const mpm_material *m, double s[4], const double L[4], double hoop_rate,
                       double rho, double dt, double *g, double dmu);

/* g2p.c: gather velocities, move particles, update J and stress; returns STATUS_* */
int mpm_g2p(const mpm_grid *g, const mpm_material *m, const mpm_bc *bc, mpm_particles *p,
            const double *g_node, double dt, double flip, int threads, ptrdiff_t *bad, int phase);
/* the same, also giving the support boxes of the particles at their new place: tbox[t] of
 * thread t's tile and (with two threads or more) bbox[b] of block b */
/* G2P_FULL: the USL update (quadratic spline, uGIMP). The linear spline's step splits it (step.c):
 * G2P_REMAP_MOVE velocities and positions from the updated grid, then G2P_REMAP_STRAIN the velocity
 * gradient, J and the stress from the particles' new velocities mapped back to the grid. */
enum { G2P_FULL = 0, G2P_REMAP_MOVE = 1, G2P_REMAP_STRAIN = 2 };
int mpm_g2p_boxed(const mpm_grid *g, const mpm_material *m, mpm_particles *p, const double *g_node,
                  double dt, double flip, int threads, ptrdiff_t *bad, mpm_box *tbox, mpm_box *bbox,
                  int phase);

/* g2p.c: one pass of the split step orders: phase is a sum of G2P_VELOCITY (v_p, APIC's
 * C_p), G2P_MOVE (x_p) and G2P_STRESS (J_p, stress); the formulas are those of mpm_g2p */
enum { G2P_VELOCITY = 1, G2P_MOVE = 2, G2P_STRESS = 4 };
int mpm_g2p_phase(const mpm_grid *g, const mpm_material *m, mpm_particles *p, const double *g_node,
                  double dt, double flip, int phase, int threads, ptrdiff_t *bad);

/* sort.c: particles reordered by grid cell (counting sort, row-major cells) and back */
typedef struct {
    ptrdiff_t n, n_cells;
    ptrdiff_t *order; /* order[k]: the caller's index of the particle now at k */
    ptrdiff_t *perm, *count;
    double *buf; /* P_F_COLS n doubles (the widest particle row) */
} mpm_sorter;
int mpm_sorter_init(mpm_sorter *s, const mpm_grid *g, ptrdiff_t n); /* 0, or -1: no memory */
void mpm_sorter_free(mpm_sorter *s);
void mpm_sort_by_cell(const mpm_grid *g, mpm_particles *p, mpm_sorter *s, int threads);
void mpm_unsort(mpm_particles *p, mpm_sorter *s, int threads); /* the caller's order */

/* pressure.c: the pressure of each particle that carries stress replaced by the
 * mass-weighted linear least-squares fit over its grid cell (PRESSURE_LINEAR); c_work holds
 * P_WORK nx ny doubles per thread, and thread t's particles (tile n t / T .. n (t + 1) / T)
 * must have their cells inside tbox[t] */
#define P_WORK 9
void mpm_pressure_average(const mpm_grid *g, const mpm_material *m, mpm_particles *p,
                          double *c_work, int threads, const mpm_box *tbox);

/* cloud.c: the components of the points x (n, 2) linked at distances <= r; labels[i]
 * numbers them in the order of their lowest index. Returns 0, STATUS_NONFINITE,
 * STATUS_NO_MEMORY or CLOUD_TOO_SPREAD (more than 1e9 cells of side r across). */
int mpm_cloud_components(const double *x, ptrdiff_t n, double r, ptrdiff_t *labels,
                         ptrdiff_t *n_components);

/* g2p.c: out (n, 2) = sum_I N_Ip u_I of the velocity slots 1, 2 of g_node (XPIC's gather) */
void mpm_gather_velocity(const mpm_grid *g, const double *g_node, const mpm_particles *p,
                         double *out, int threads);

/* xpic.c: XPIC(m) (Hammerquist & Nairn 2017): order m >= 1 (1 = PIC), its two grids (G_NF a
 * node) and three particle arrays; init returns 0, or -1 with nothing held. prepare, after
 * the step's grid update and before its G2P, forms each particle's correction to the FLIP
 * velocity; apply, after the G2P, adds it. */
typedef struct {
    int order;
    double *g_v, *g_sum, *p_u, *p_corr, *p_zero;
} mpm_xpic;
int mpm_xpic_init(mpm_xpic *x, const mpm_grid *g, ptrdiff_t n, int order);
void mpm_xpic_free(mpm_xpic *x);
void mpm_xpic_prepare(mpm_xpic *x, const mpm_grid *g, const mpm_bc *now, const mpm_particles *p,
                      const double *g_node, double *g_work, int nt, mpm_box region,
                      const mpm_box *tbox, const mpm_box *bbox);
void mpm_xpic_apply(const mpm_xpic *x, mpm_particles *p, int nt);

/* depth.c: each particle's layer-depth friction into p->dmu from the column tops (top:
 * nt x (nx - 1) doubles of workspace) */
void mpm_depth_friction(const mpm_grid *g, const mpm_material *m, const mpm_bc *bc,
                        mpm_particles *p, double *top, int nt);
/* step.c: n_steps in the step order `order`; returns STATUS_* (or STATUS_NO_MEMORY) and the steps
 * done. sort_every > 0 sorts the particles by cell every that many steps (they are handed back in
 * the caller's order); 0 never sorts. pressure = PRESSURE_LINEAR projects the pressure after every
 * stress update (pressure.c). xpic > 0 replaces the FLIP/PIC blend by XPIC(xpic) (flip
 * must be 1; xpic.c) on the steps whose index k = round(t0 / dt) + step is a multiple of
 * xpic_every >= 1 (1: every step), pure FLIP on the others; 0 keeps the blend. */
int mpm_advance(const mpm_grid *g, const mpm_material *m, const mpm_bc *bc, mpm_particles *p,
                double *g_node, double *g_work, double t0, double dt, double flip, long n_steps,
                int threads, int sort_every, int pressure, int order, int xpic, long xpic_every,
                long *steps_done, ptrdiff_t *bad, double *ke_max);

#endif
