/*
 * step.c -- the time loop. One call advances n_steps explicit steps (or stops at the first
 * failure) without returning to Python. The named phases:
 *   sort         every sort_every steps, the particles by cell (sort.c)
 *   p2g          mass, momentum, internal force and gravity to the grid
 *   grid_update  nodal velocities with gravity and the boundary conditions (dt = 0: the
 *                velocity p_I / m_I with the boundary conditions only, no force); after
 *                the update with dt the largest grid kinetic energy of the call is kept
 *                (ke_max, the rest detection's)
 *   g2p          velocities, positions, J and stress from the grid (all at once: mpm_g2p;
 *                a part: mpm_g2p_phase, G2P_VELOCITY / G2P_MOVE / G2P_STRESS)
 *   pressure     (pressure = "linear" only) the pressure projected after the stress update
 * in one of three orders (solver.step_order):
 *   USL  (update stress last; Sulsky, Chen & Schreyer 1994, the source paper's, the default)
 *        sort, p2g, grid_update, g2p (the quadratic spline and uGIMP). The linear spline instead
 moves
 *        the particles with the updated grid (g2p G2P_REMAP_MOVE), maps their new velocities
 *        back to the grid (p2g at the new positions, the walls with Coulomb as free-slip,
 *        dt = 0) and takes the velocity gradient, J and the stress from that field
 *        (G2P_REMAP_STRAIN): the USL gradient of the updated grid velocity takes dt f_I / m_I
 *        from nodes that hold a sliver N of one particle's mass, which grows the stress by
 *        (c dt / h)^2 / N a step (unbounded as N -> 0: a block translating at 1 m/s went
 *        non-finite at step 131), while a mapped velocity is a weighted mean of particle
 *        velocities (Sulsky, Zhou & Schreyer 1995, the modified update). The quadratic
        spline and uGIMP do not need it: both are C1, so at a node with a sliver N ~ e^2 of
        a particle the gradient is ~e and the node's dt f_I / m_I ~ 1 / e, a bounded
        product (a block translating across cells stays stress-free, tests/test_gimp.py)
 *        CPDI1 takes the linear spline's modified update: a domain stretched thin (half-width
 *        b across) that straddles a node line gives the nodes on one side only its two
 *        corners there, a mass share ~ b / h with a gradient ~ 1 / h, so f_I / m_I ~ sigma /
 *        (rho b), the linear spline's sliver in the thin direction (plain USL at a = 0.7, 32
 *        cells: domains stretched 5 times, aspect 22, went non-finite at step 18979; with the
 *        mapped-back velocity the run ends at rest)
 *   MUSL (modified USL; Sulsky, Zhou & Schreyer 1995; Nairn 2003)
 *        sort, p2g, grid_update, g2p velocity; p2g of the new particle momentum (at the same
 *        positions, so with the same N_Ip), grid_update dt = 0, g2p move + stress: the
 *        gradient, and the motion, come from the grid velocity mapped back from the particles
 *   USF  (update stress first; Bardenhagen 2002)
 *        sort, p2g, grid_update dt = 0, g2p stress (from the gradient of the P2G velocity
 *        of the step's start), pressure, p2g (the force of the new stress), grid_update,
 *        g2p velocity + move
 * With the linear spline and APIC, the maps that only give the strain rate (USL's remap,
 * MUSL's remap, USF's first P2G) map v_p without the affine term (g2p.c header).
 * Only the active region is touched: the support box of the particles grown by its mirror
 * images. G2P hands each thread's new box to the next P2G, and P2G clears the union of the
 * last region and the new one, so every node outside the region stays zero.
 * The workspace (sort buffers, cell sums) is allocated once per call, never inside the step.
 */
#include <math.h>
#include <stdlib.h>
#include "mpm.h"
#include "fluidity.h"

/* MODEL_NONLOCAL: the stress phases leave the trial stress; the fluidity step returns it
 * (fluidity.c). A no-op for the other models. */
static void ngf_hook(const mpm_grid *g, const mpm_material *m, mpm_particles *p, double dt,
                     double *fl_work, int nt, int status)
{
    if (fl_work != NULL && status == STATUS_OK) mpm_fluidity_update(g, m, p, dt, fl_work, nt);
}

/* XPIC(m) (xpic.c; NULL: the blend): the correction formed at the particles' place before
 * the velocity G2P, added after it */
static void xpic_before(mpm_xpic *x, const mpm_grid *g, const mpm_bc *now, const mpm_particles *p,
                        const double *g_node, double *g_work, int nt, mpm_box region,
                        const mpm_box *tbox, const mpm_box *bbox)
{
    if (x != NULL) mpm_xpic_prepare(x, g, now, p, g_node, g_work, nt, region, tbox, bbox);
}
static void xpic_after(const mpm_xpic *x, mpm_particles *p, int nt, int status)
{
    if (x != NULL && status == STATUS_OK) mpm_xpic_apply(x, p, nt);
}

/* every step's grid kinetic energy after its update with dt: no output aliasing */
static void track_ke(const mpm_grid *g, const mpm_bc *now, const double *g_node, mpm_box region,
                     int nt, double *ke_max)
{
    const double ke = mpm_grid_kinetic_energy(g, now, g_node, region, nt);
    if (ke > *ke_max) *ke_max = ke;
}

int mpm_advance(const mpm_grid *g, const mpm_material *m, const mpm_bc *bc, mpm_particles *p,
                double *g_node, double *g_work, double t0, double dt, double flip, long n_steps,
                int threads, int sort_every, int pressure, int order, int xpic, long xpic_every,
                long *steps_done, ptrdiff_t *bad, double *ke_max)
{
    const int nt = threads < 1 ? 1 : threads > 256 ? 256 : threads;
    mpm_box tbox[256], bbox[256 * MPM_BLOCKS];
    mpm_sorter sorter;
    const int sorting = sort_every > 0 && p->n > 1;
    mpm_bc now = *bc; /* bc->gate_y is the gate's bottom at t = 0 */
    int status = STATUS_OK;
    long step = 0;
    *bad = -1;
    status = mpm_check_inside(g, p, bad);
    if (status != STATUS_OK) {
        *steps_done = 0;
        return status;
    }
    double *c_work = NULL;
    if (pressure != PRESSURE_PARTICLE) {
        c_work = malloc(sizeof(double) * P_WORK * (size_t)g->nx * (size_t)g->ny * (size_t)nt);
        if (c_work == NULL) {
            *steps_done = 0;
            return STATUS_NO_MEMORY;
        }
    }
    double *fl_work = NULL;
    if (m->model == MODEL_NONLOCAL) {
        if (p->g == NULL) {
            free(c_work);
            *steps_done = 0;
            return STATUS_NO_MEMORY; /* the caller must give the fluidity array */
        }
        fl_work = malloc(sizeof(double) * mpm_fluidity_work_size(g, p->n, nt));
        if (fl_work == NULL) {
            free(c_work);
            *steps_done = 0;
            return STATUS_NO_MEMORY;
        }
        fl_work[0] = 0.0; /* no nodal fluidity yet: the first step projects p->g */
    }
    /* the layer-depth friction (depth.c): each particle's shift, then the column tops */
    double *df_work = NULL;
    if (m->depth_friction) {
        df_work = malloc(sizeof(double) * ((size_t)p->n + (size_t)nt * (size_t)g->nx));
        if (df_work == NULL) {
            free(c_work);
            free(fl_work);
            *steps_done = 0;
            return STATUS_NO_MEMORY;
        }
        p->dmu = df_work;
    }
    mpm_xpic xp = {0, NULL, NULL, NULL, NULL, NULL};
    if (xpic > 0 && mpm_xpic_init(&xp, g, p->n, xpic) != 0) {
        free(c_work);
        free(fl_work);
        free(df_work);
        p->dmu = NULL;
        *steps_done = 0;
        return STATUS_NO_MEMORY;
    }
    mpm_xpic *const xp_on = xpic > 0 ? &xp : NULL;
    /* the steps XPIC runs on: every xpic_every-th of the run, counted from t = 0 so that the
     * pattern does not depend on how the run is cut into calls */
    const long k0 = dt > 0.0 ? (long)llround(t0 / dt) : 0, every = xpic_every > 1 ? xpic_every : 1;
    if (sorting) {
        if (mpm_sorter_init(&sorter, g, p->n) != 0) {
            mpm_xpic_free(&xp);
            free(c_work);
            free(fl_work);
            free(df_work);
            p->dmu = NULL;
            *steps_done = 0;
            return STATUS_NO_MEMORY;
        }
        mpm_sort_by_cell(g, p, &sorter, nt);
    }
    mpm_particle_boxes(g, p, nt, tbox, bbox);
    mpm_box last = box_full(g); /* what g_node holds on entry is unknown: clear it all */
    /* the maps whose grid velocity only gives the strain rate (USL-linear's remap, MUSL's
     * remap, USF's first P2G): linear APIC maps v_p alone there (g2p.c header) */
    mpm_grid flat = *g;
    if (g->shape == SHAPE_LINEAR) flat.transfer = TRANSFER_FLIP;
    const mpm_grid *strain_map = &flat;
    for (step = 0; step < n_steps; step++) {
        now.gate_y = bc->gate_y + bc->gate_speed * (t0 + step * dt);
        mpm_xpic *const xpp = (k0 + step) % every == 0 ? xp_on : NULL;
        if (sorting && step > 0 && step % sort_every == 0) {
            mpm_sort_by_cell(g, p, &sorter, nt);
            mpm_particle_boxes(g, p, nt, tbox, bbox);
        }
        if (df_work != NULL) mpm_depth_friction(g, m, &now, p, df_work + p->n, nt);
        mpm_box active = box_empty();
        for (int t = 0; t < nt; t++) active = box_union(active, tbox[t]);
        mpm_box region = mpm_region_with_mirrors(g, &now, active);
        mpm_p2g_boxed(order == ORDER_USF ? strain_map : g, p, bc->gravity, g_node, g_work, nt,
                      box_union(last, region), region, tbox, bbox);
        last = region;
        if (order == ORDER_USL) {
            mpm_grid_update_boxed(g, &now, g_node, dt, nt, region);
            if (ke_max != NULL) track_ke(g, &now, g_node, region, nt, ke_max);
            xpic_before(xpp, g, &now, p, g_node, g_work, nt, region, tbox, bbox);
            /* C1 shapes: no modified update */
            if (g->shape == SHAPE_QUADRATIC || g->shape == SHAPE_GIMP) {
                status = mpm_g2p_boxed(g, m, p, g_node, dt, flip, nt, bad, tbox, bbox, G2P_FULL);
                xpic_after(xpp, p, nt, status);
                ngf_hook(g, m, p, dt, fl_work, nt, status);
            } else {
                /* 3b (linear, CPDI): the strain rate from the new particle velocities,
                 * mapped back */
                status =
                    mpm_g2p_boxed(g, m, p, g_node, dt, flip, nt, bad, tbox, bbox, G2P_REMAP_MOVE);
                if (status != STATUS_OK) break;
                xpic_after(xpp, p, nt, status);
                mpm_box moved = box_empty();
                for (int t = 0; t < nt; t++) moved = box_union(moved, tbox[t]);
                const mpm_box remap = mpm_region_with_mirrors(g, &now, moved);
                mpm_p2g_boxed(strain_map, p, 0.0, g_node, g_work, nt, box_union(last, remap), remap,
                              tbox, bbox);
                mpm_bc walls = now; /* the walls' constraints, no friction impulse */
                if (walls.base == BASE_COULOMB) walls.base = BASE_FREE_SLIP;
                mpm_grid_update_boxed(g, &walls, g_node, 0.0, nt, remap);
                status =
                    mpm_g2p_boxed(g, m, p, g_node, dt, flip, nt, bad, tbox, bbox, G2P_REMAP_STRAIN);
                ngf_hook(g, m, p, dt, fl_work, nt, status);
                last = remap;
            }
        } else if (order == ORDER_MUSL) {
            mpm_grid_update_boxed(g, &now, g_node, dt, nt, region);
            if (ke_max != NULL) track_ke(g, &now, g_node, region, nt, ke_max);
            xpic_before(xpp, g, &now, p, g_node, g_work, nt, region, tbox, bbox);
            status = mpm_g2p_phase(g, m, p, g_node, dt, flip, G2P_VELOCITY, nt, bad);
            if (status != STATUS_OK) break;
            xpic_after(xpp, p, nt, status);
            mpm_p2g_boxed(strain_map, p, bc->gravity, g_node, g_work, nt, region, region, tbox,
                          bbox);
            mpm_grid_update_boxed(g, &now, g_node, 0.0, nt, region);
            status = mpm_g2p_phase(g, m, p, g_node, dt, flip, G2P_MOVE | G2P_STRESS, nt, bad);
            ngf_hook(g, m, p, dt, fl_work, nt, status);
            if (status == STATUS_OK) mpm_particle_boxes(g, p, nt, tbox, bbox);
        } else { /* ORDER_USF */
            mpm_grid_update_boxed(g, &now, g_node, 0.0, nt, region);
            status = mpm_g2p_phase(g, m, p, g_node, dt, flip, G2P_STRESS, nt, bad);
            if (status != STATUS_OK) break;
            ngf_hook(g, m, p, dt, fl_work, nt, status);
            if (c_work != NULL) mpm_pressure_average(g, m, p, c_work, nt, tbox);
            mpm_box force_region = region;
            if (g->shape == SHAPE_CPDI) { /* the new F moved the domains' corners */
                mpm_particle_boxes(g, p, nt, tbox, bbox);
                mpm_box grown = box_empty();
                for (int t = 0; t < nt; t++) grown = box_union(grown, tbox[t]);
                force_region = mpm_region_with_mirrors(g, &now, grown);
                mpm_p2g_boxed(g, p, bc->gravity, g_node, g_work, nt,
                              box_union(region, force_region), force_region, tbox, bbox);
                last = force_region;
            } else {
                mpm_p2g_boxed(g, p, bc->gravity, g_node, g_work, nt, region, region, tbox, bbox);
            }
            region = force_region;
            mpm_grid_update_boxed(g, &now, g_node, dt, nt, region);
            if (ke_max != NULL) track_ke(g, &now, g_node, region, nt, ke_max);
            xpic_before(xpp, g, &now, p, g_node, g_work, nt, region, tbox, bbox);
            status = mpm_g2p_phase(g, m, p, g_node, dt, flip, G2P_VELOCITY | G2P_MOVE, nt, bad);
            xpic_after(xpp, p, nt, status);
            if (status == STATUS_OK) mpm_particle_boxes(g, p, nt, tbox, bbox);
        }
        if (status != STATUS_OK) break;
        if (c_work != NULL && order != ORDER_USF) mpm_pressure_average(g, m, p, c_work, nt, tbox);
    }
    mpm_xpic_free(&xp);
    free(c_work);
    free(fl_work);
    free(df_work);
    p->dmu = NULL;
    if (sorting) {
        if (*bad >= 0) *bad = sorter.order[*bad];
        mpm_unsort(p, &sorter, nt);
        mpm_sorter_free(&sorter);
    }
    *steps_done = step;
    return status;
}
