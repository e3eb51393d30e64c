/*
 * _core_module.c -- the only file that includes Python.h: it parses arguments, checks the
 * arrays (float64, C-contiguous, writable, the right shape; never a silent copy, since the
 * kernels work in place), releases the GIL around the plain-C kernels and returns.
 *
 * Every function takes the particle arrays as one tuple
 *     particles = (p_x (n,2), p_v (n,2), p_stress (n,4), p_mass (n,), p_vol0 (n,), p_J (n,),
 *                  p_C (n,4)[, p_F (n,5)])   (without p_F the deformation gradient is not tracked)
 * and every scalar setting in one dict built by mpm/solver.py (keys listed in parse_*).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <numpy/arrayobject.h>
#include "mpm.h"
#include "fluidity.h"

/* ---- argument helpers (one copy each) ------------------------------------------------ */

/* a ValueError whose message holds numbers: PyErr_Format has no float conversions (a %g
 * would stand in the message as it is), so the C library formats it */
static void value_error(const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    PyErr_SetString(PyExc_ValueError, msg);
}

static double *checked(PyObject *obj, const char *name, npy_intp rows, npy_intp cols)
{
    if (!PyArray_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be a numpy array", name);
        return NULL;
    }
    PyArrayObject *a = (PyArrayObject *)obj;
    if (PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_IS_C_CONTIGUOUS(a) || !PyArray_ISWRITEABLE(a)) {
        PyErr_Format(PyExc_TypeError, "%s must be a writable C-contiguous float64 array", name);
        return NULL;
    }
    const int want_ndim = cols > 0 ? 2 : 1;
    if (PyArray_NDIM(a) != want_ndim || (rows >= 0 && PyArray_DIM(a, 0) != rows)
        || (cols > 0 && PyArray_DIM(a, 1) != cols)) {
        PyErr_Format(PyExc_ValueError, "%s has the wrong shape (want (%zd%s%zd%s))", name,
                     (Py_ssize_t)rows, cols > 0 ? ", " : "", (Py_ssize_t)(cols > 0 ? cols : 0),
                     cols > 0 ? "" : ",");
        return NULL;
    }
    return (double *)PyArray_DATA(a);
}

static int get_double(PyObject *d, const char *key, double *out)
{
    PyObject *v = PyDict_GetItemString(d, key); /* borrowed */
    if (v == NULL) {
        PyErr_Format(PyExc_KeyError, "settings lack '%s'", key);
        return -1;
    }
    *out = PyFloat_AsDouble(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int get_int(PyObject *d, const char *key, int *out)
{
    double x;
    if (get_double(d, key, &x) < 0) return -1;
    *out = (int)x;
    return 0;
}

static int parse_grid(PyObject *s, mpm_grid *g)
{
    if (get_int(s, "shape", &g->shape) || get_int(s, "geometry", &g->geometry)
        || get_int(s, "transfer", &g->transfer) || get_int(s, "nx", &g->nx)
        || get_int(s, "ny", &g->ny) || get_double(s, "h", &g->h) || get_double(s, "ox", &g->ox)
        || get_double(s, "oy", &g->oy))
        return -1;
    if (g->nx < 2 || g->ny < 2 || !(g->h > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "grid needs nx, ny >= 2 and h > 0");
        return -1;
    }
    g->inv_h = 1.0 / g->h;
    /* the uGIMP particle half-width "lp" [m] (shape.h), needed by that shape only */
    g->lp_g = 0.0;
    g->cpdi_aspect = INFINITY;
    if (g->shape == SHAPE_CPDI) { /* CPDI1: the undeformed domain's half-width, FLIP */
        double lp;
        if (get_double(s, "lp", &lp)) return -1;
        g->lp_g = lp * g->inv_h;
        if (!(g->lp_g > 0.0 && isfinite(g->lp_g))) {
            value_error("lp (the CPDI particle domain's half-width) must be > 0 m (got %g m)", lp);
            return -1;
        }
        if (g->transfer != TRANSFER_FLIP) {
            PyErr_SetString(PyExc_ValueError, "shape cpdi is built for transfer flip only (APIC "
                                              "is not)");
            return -1;
        }
        if (get_double(s, "cpdi_aspect", &g->cpdi_aspect)) return -1;
        if (!(g->cpdi_aspect >= 1.0)) { /* INFINITY allowed: the unbounded domains */
            value_error("cpdi_aspect (the largest aspect ratio of a CPDI particle domain) must be "
                        ">= 1 or inf (got %g)",
                        g->cpdi_aspect);
            return -1;
        }
    }
    if (g->shape == SHAPE_GIMP) {
        double lp;
        if (get_double(s, "lp", &lp)) return -1;
        g->lp_g = lp * g->inv_h;
        if (!(g->lp_g > 0.0 && g->lp_g <= 0.5)) {
            value_error("lp (the uGIMP particle half-width) must be in (0, h / 2] = (0, %g] m "
                        "for its three-node support (got %g m)",
                        0.5 * g->h, lp);
            return -1;
        }
    }
    return 0;
}

/* CPDI's particle domains need the tracked deformation gradient p_F, and the nonlocal
 * model's fluidity (fluidity.c) has no CPDI projection: -1 with the error set, else 0 */
static int check_cpdi(const mpm_grid *g, const mpm_particles *p, const mpm_material *m)
{
    if (g->shape != SHAPE_CPDI) return 0;
    if (p->F == NULL) {
        PyErr_SetString(PyExc_ValueError, "shape cpdi needs p_F (n,5), the particle domains' "
                                          "deformation gradient");
        return -1;
    }
    if (m != NULL && m->model == MODEL_NONLOCAL) {
        PyErr_SetString(PyExc_ValueError, "shape cpdi is not built for the nonlocal model");
        return -1;
    }
    return 0;
}

/* the nonlocal model's A^2 d^2 (settings "nl_k"; optional, 0 for the other models) */
static int parse_nonlocal(PyObject *s, mpm_material *m)
{
    m->nl_k = m->nl_tol = 0.0;
    m->nl_maxit = 0;
    m->nl_form = NL_FORM_STEADY;
    m->nl_zero_j = -1; /* set with the base by nonlocal_base_row */
    if (PyDict_GetItemString(s, "nl_form") != NULL && get_int(s, "nl_form", &m->nl_form)) return -1;
    if (m->nl_form != NL_FORM_STEADY && m->nl_form != NL_FORM_DYNAMIC) {
        PyErr_Format(PyExc_ValueError,
                     "settings['nl_form'] must be 0 (steady) or 1 (dynamic), got %d", m->nl_form);
        return -1;
    }
    if (PyDict_GetItemString(s, "nl_maxit") != NULL && get_int(s, "nl_maxit", &m->nl_maxit))
        return -1;
    if (PyDict_GetItemString(s, "nl_tol") != NULL && get_double(s, "nl_tol", &m->nl_tol)) return -1;
    if (PyDict_GetItemString(s, "nl_k") == NULL) return 0;
    return get_double(s, "nl_k", &m->nl_k);
}

/* the optional yield_shape key (absent: YIELD_SHAPE_CIRCLE, the cone of constitutive.h) */
static int parse_yield_shape(PyObject *s, mpm_material *m)
{
    m->yield_shape = YIELD_SHAPE_CIRCLE;
    if (PyDict_GetItemString(s, "yield_shape") == NULL) return 0;
    return get_int(s, "yield_shape", &m->yield_shape);
}

/* the hysteretic mu(I)'s optional mu_start and mu_floor (constitutive.h 7.; absent: off) */
static int parse_hysteresis(PyObject *s, mpm_material *m)
{
    m->hysteretic = 0;
    m->mu_start = m->mu_floor = 0.0;
    if (PyDict_GetItemString(s, "mu_start") == NULL) return 0;
    if (get_double(s, "mu_start", &m->mu_start) || get_double(s, "mu_floor", &m->mu_floor))
        return -1;
    if (!(m->mu_floor >= m->mu_s && m->mu_start >= m->mu_floor)) {
        value_error("settings need mu_s <= mu_floor <= mu_start, got %g, %g, %g", m->mu_s,
                    m->mu_floor, m->mu_start);
        return -1;
    }
    m->hysteretic = m->model == MODEL_MU_I;
    return 0;
}

/* the dilatant mu(I)'s optional keys (constitutive.h 8.; dil_k absent: off) */
static int parse_dilatancy(PyObject *s, mpm_material *m)
{
    m->dilatant = 0;
    m->dil_k = m->dil_phi_c = m->dil_b = m->dil_rho_s = m->dil_i0 = m->dil_rho_free = 0.0;
    if (PyDict_GetItemString(s, "dil_k") == NULL) return 0;
    if (get_double(s, "dil_k", &m->dil_k) || get_double(s, "dil_phi_c", &m->dil_phi_c)
        || get_double(s, "dil_b", &m->dil_b) || get_double(s, "dil_rho_s", &m->dil_rho_s)
        || get_double(s, "dil_i0", &m->dil_i0) || get_double(s, "dil_rho_free", &m->dil_rho_free)
        || get_int(s, "dil_contracts", &m->dil_contracts))
        return -1;
    m->dil_state = 0;
    if (PyDict_GetItemString(s, "dil_state") != NULL && get_int(s, "dil_state", &m->dil_state))
        return -1;
    if (!(m->dil_k >= 0.0 && m->dil_b >= 0.0 && m->dil_rho_s > 0.0 && m->dil_i0 > 0.0
          && m->dil_phi_c > 0.0 && m->dil_rho_free >= 0.0)) {
        value_error("settings need dil_k >= 0, dil_b >= 0, dil_rho_s > 0, dil_i0 > 0, "
                    "dil_phi_c > 0 and dil_rho_free >= 0, got %g, %g, %g, %g, %g, %g",
                    m->dil_k, m->dil_b, m->dil_rho_s, m->dil_i0, m->dil_phi_c, m->dil_rho_free);
        return -1;
    }
    if (m->model == MODEL_MU_I && m->hysteretic) {
        PyErr_SetString(PyExc_ValueError, "the dilatant and the hysteretic mu(I) do not combine");
        return -1;
    }
    m->dilatant = m->model == MODEL_MU_I;
    return 0;
}

/* the layer-depth friction's optional keys (constitutive.h 9.; df_rise absent: off) */
static int parse_depth_friction(PyObject *s, mpm_material *m)
{
    m->depth_friction = 0;
    m->df_rise = m->df_len = m->df_half = 0.0;
    m->df_floor = 0;
    if (PyDict_GetItemString(s, "df_rise") == NULL) return 0;
    if (get_double(s, "df_rise", &m->df_rise) || get_double(s, "df_len", &m->df_len)
        || get_double(s, "df_half", &m->df_half) || get_int(s, "df_floor", &m->df_floor))
        return -1;
    if (!(m->df_rise >= 0.0 && m->df_len > 0.0 && m->df_half >= 0.0)) {
        value_error("settings need df_rise >= 0, df_len > 0 and df_half >= 0, got %g, %g, %g",
                    m->df_rise, m->df_len, m->df_half);
        return -1;
    }
    if (m->model != MODEL_MU_I || m->hysteretic || m->dilatant) {
        PyErr_SetString(PyExc_ValueError,
                        "the layer-depth friction applies to the plain mu(I) only");
        return -1;
    }
    m->depth_friction = 1;
    return 0;
}

static int parse_material(PyObject *s, mpm_material *m)
{
    return get_int(s, "model", &m->model) || get_double(s, "G", &m->G)
                   || get_double(s, "lam", &m->lam) || get_double(s, "rho_c", &m->rho_c)
                   || get_double(s, "mu_s", &m->mu_s) || get_double(s, "mu_2", &m->mu_2)
                   || get_double(s, "xi", &m->xi) || get_double(s, "mu_dp", &m->mu_dp)
                   || get_double(s, "c_dp", &m->c_dp) || parse_yield_shape(s, m)
                   || parse_nonlocal(s, m) || parse_hysteresis(s, m) || parse_dilatancy(s, m)
                   || parse_depth_friction(s, m)
               ? -1
               : 0;
}

/* the dynamic nonlocal form holds g = 0 on the node row of a no-slip base (fluidity.h) */
static void nonlocal_base_row(const mpm_grid *g, const mpm_bc *bc, mpm_material *m)
{
    m->nl_zero_j = m->nl_form == NL_FORM_DYNAMIC && bc->base == BASE_NO_SLIP
                       ? (int)lround((bc->y_lo - g->oy) * g->inv_h)
                       : -1;
}

/* the optional obstacle keys of the settings (none: no obstacle); obstacle_impulse, when
 * given, is a writable float64 array of 3 that the step loop adds the obstacle's impulse to */
static int parse_obstacle(PyObject *s, mpm_bc *bc)
{
    bc->obstacle_x = bc->obstacle_top = INFINITY;
    bc->obstacle_mu = 0.0;
    bc->obstacle_friction = OBSTACLE_FRICTIONLESS;
    bc->obstacle_impulse = NULL;
    if (PyDict_GetItemString(s, "obstacle_x") == NULL) return 0;
    if (get_double(s, "obstacle_x", &bc->obstacle_x)
        || get_double(s, "obstacle_top", &bc->obstacle_top)
        || get_double(s, "obstacle_mu", &bc->obstacle_mu)
        || get_int(s, "obstacle_friction", &bc->obstacle_friction))
        return -1;
    PyObject *imp = PyDict_GetItemString(s, "obstacle_impulse");
    if (imp != NULL && imp != Py_None
        && !(bc->obstacle_impulse = checked(imp, "obstacle_impulse", 3, 0)))
        return -1;
    return 0;
}

static int parse_bc(PyObject *s, mpm_bc *bc)
{
    if (parse_obstacle(s, bc)) return -1;
    bc->linear_walls = 0;
    return get_int(s, "base", &bc->base) || get_double(s, "base_mu", &bc->base_mu)
                   || get_double(s, "x_lo", &bc->x_lo) || get_double(s, "x_hi", &bc->x_hi)
                   || get_double(s, "y_lo", &bc->y_lo) || get_double(s, "y_hi", &bc->y_hi)
                   || get_double(s, "gate_x", &bc->gate_x) || get_double(s, "gate_y0", &bc->gate_y)
                   || get_double(s, "gate_speed", &bc->gate_speed)
                   || get_double(s, "gravity", &bc->gravity)
                   || get_double(s, "damping", &bc->damping)
                   || get_double(s, "local_damping", &bc->local_damping)
               ? -1
               : 0;
}

static int parse_particles(PyObject *tup, mpm_particles *p)
{
    const Py_ssize_t len = PyTuple_Check(tup) ? PyTuple_GET_SIZE(tup) : -1;
    if (len != 7 && len != 8) {
        PyErr_SetString(PyExc_TypeError,
                        "particles must be the tuple (p_x, p_v, p_stress, p_mass, p_vol0, p_J, "
                        "p_C[, p_F])");
        return -1;
    }
    PyObject *first = PyTuple_GET_ITEM(tup, 0);
    if (!PyArray_Check(first) || PyArray_NDIM((PyArrayObject *)first) != 2) {
        PyErr_SetString(PyExc_ValueError, "p_x must be an (n, 2) array");
        return -1;
    }
    const npy_intp n = PyArray_DIM((PyArrayObject *)first, 0);
    p->n = n;
    p->F = NULL;   /* p_F is optional: without it F is not tracked */
    p->g = NULL;   /* the NGF fluidity comes separately (parse_fluidity) */
    p->dmu = NULL; /* the step loop's own scratch (depth.c) */
    return (p->x = checked(first, "p_x", n, 2))
                   && (p->v = checked(PyTuple_GET_ITEM(tup, 1), "p_v", n, 2))
                   && (p->stress = checked(PyTuple_GET_ITEM(tup, 2), "p_stress", n, 4))
                   && (p->mass = checked(PyTuple_GET_ITEM(tup, 3), "p_mass", n, 0))
                   && (p->vol0 = checked(PyTuple_GET_ITEM(tup, 4), "p_vol0", n, 0))
                   && (p->J = checked(PyTuple_GET_ITEM(tup, 5), "p_J", n, 0))
                   && (p->C = checked(PyTuple_GET_ITEM(tup, 6), "p_C", n, 4))
                   && (len == 7 || (p->F = checked(PyTuple_GET_ITEM(tup, 7), "p_F", n, P_F_COLS)))
               ? 0
               : -1;
}

static int parse_grid_buffers(PyObject *g_node_obj, PyObject *g_work_obj, const mpm_grid *g,
                              int threads, double **g_node, double **g_work)
{
    const npy_intp nn = (npy_intp)g->nx * g->ny;
    if (!(*g_node = checked(g_node_obj, "g_node", nn, G_NF))) return -1;
    if (!PyArray_Check(g_work_obj)
        || PyArray_SIZE((PyArrayObject *)g_work_obj)
               < (npy_intp)(threads > 1 ? threads - 1 : 0) * nn * G_NF) {
        PyErr_SetString(PyExc_ValueError, "g_work must hold (threads - 1) grids");
        return -1;
    }
    *g_work = (double *)PyArray_DATA((PyArrayObject *)g_work_obj);
    return 0;
}

static int parse_threads(PyObject *s, int *threads)
{
    if (get_int(s, "threads", threads)) return -1;
    if (*threads < 1) {
        PyErr_SetString(PyExc_ValueError, "threads must be >= 1");
        return -1;
    }
    return 0;
}

/* the local laws whose return reads and writes a state per particle in p_g */
static int local_state(const mpm_material *m)
{
    return m->hysteretic || (m->dilatant && m->dil_state);
}

/* the models that carry a state per particle in p_g (the nonlocal fluidity too) */
static int needs_state(const mpm_material *m)
{
    return m->model == MODEL_NONLOCAL || local_state(m);
}

/* the particles' fluidity p_g (n,) when the model is MODEL_NONLOCAL or the hysteretic mu(I)
 * (required then: the state the step carries), else ignored (None allowed) */
static int parse_fluidity(PyObject *obj, const mpm_material *m, mpm_particles *p)
{
    if (!needs_state(m)) return 0;
    if (obj == NULL || obj == Py_None) {
        PyErr_SetString(PyExc_ValueError,
                        m->model == MODEL_NONLOCAL
                            ? "the nonlocal model needs the fluidity array p_g (n,)"
                            : (m->hysteretic ? "the hysteretic mu(I) needs the state array p_g (n,)"
                                             : "the dilatant mu(I) with a packing state needs "
                                               "the state array p_g (n,)"));
        return -1;
    }
    return (p->g = checked(obj, "p_g", p->n, 0)) ? 0 : -1;
}

/* ---- wrappers ------------------------------------------------------------------------ */

static PyObject *py_advance(PyObject *self, PyObject *args)
{
    PyObject *ptup, *gn_obj, *gw_obj, *s, *pg_obj = NULL;
    long n_steps;
    mpm_grid g;
    mpm_material m;
    mpm_bc bc;
    mpm_particles p;
    double *g_node, *g_work, dt, flip, t0;
    int threads, sort_every, pressure, order = ORDER_USL, xpic = 0;
    int xpic_every = 1;
    if (!PyArg_ParseTuple(args, "OOOO!dl|O", &ptup, &gn_obj, &gw_obj, &PyDict_Type, &s, &t0,
                          &n_steps, &pg_obj))
        return NULL;
    if (parse_particles(ptup, &p) || parse_grid(s, &g) || parse_material(s, &m)
        || parse_fluidity(pg_obj, &m, &p) || parse_bc(s, &bc) || parse_threads(s, &threads)
        || get_double(s, "dt", &dt) || get_double(s, "flip", &flip)
        || get_int(s, "sort_every", &sort_every) || get_int(s, "pressure", &pressure)
        || (PyDict_GetItemString(s, "step_order") != NULL && get_int(s, "step_order", &order))
        || (PyDict_GetItemString(s, "xpic_order") != NULL && get_int(s, "xpic_order", &xpic))
        || (PyDict_GetItemString(s, "xpic_every") != NULL && get_int(s, "xpic_every", &xpic_every))
        || parse_grid_buffers(gn_obj, gw_obj, &g, threads, &g_node, &g_work)
        || check_cpdi(&g, &p, &m))
        return NULL;
    nonlocal_base_row(&g, &bc, &m);
    if (order != ORDER_USL && order != ORDER_MUSL && order != ORDER_USF) {
        PyErr_Format(PyExc_ValueError,
                     "settings['step_order'] must be 0 (usl), 1 (musl) or 2 "
                     "(usf), got %d",
                     order);
        return NULL;
    }
    if (xpic < 0 || xpic > 100 || (xpic > 0 && (flip != 1.0 || g.transfer != TRANSFER_FLIP))) {
        value_error("settings['xpic_order'] must be 0 (off) or 1 to 100 with transfer flip "
                    "and flip = 1, got %d (flip %g)",
                    xpic, flip);
        return NULL;
    }
    if (xpic_every < 1) {
        PyErr_Format(PyExc_ValueError, "settings['xpic_every'] must be >= 1 steps, got %d",
                     xpic_every);
        return NULL;
    }
    long done = 0;
    ptrdiff_t bad = -1;
    double ke_max = 0.0;
    int status;
    Py_BEGIN_ALLOW_THREADS status =
        mpm_advance(&g, &m, &bc, &p, g_node, g_work, t0, dt, flip, n_steps, threads, sort_every,
                    pressure, order, xpic, xpic_every, &done, &bad, &ke_max);
    Py_END_ALLOW_THREADS if (status == STATUS_NO_MEMORY) return PyErr_NoMemory();
    return Py_BuildValue("ilnd", status, done, (Py_ssize_t)bad, ke_max);
}

static PyObject *py_cpdi_weights(PyObject *self, PyObject *args)
{
    PyObject *x_obj, *f_obj, *s;
    mpm_grid g;
    if (!PyArg_ParseTuple(args, "OOO!", &x_obj, &f_obj, &PyDict_Type, &s) || parse_grid(s, &g))
        return NULL;
    if (g.shape != SHAPE_CPDI) {
        PyErr_SetString(PyExc_ValueError, "cpdi_weights: settings['shape'] must be SHAPE_CPDI");
        return NULL;
    }
    if (!PyArray_Check(x_obj) || PyArray_NDIM((PyArrayObject *)x_obj) != 2) {
        PyErr_SetString(PyExc_ValueError, "p_x must be an (n, 2) array");
        return NULL;
    }
    const npy_intp n = PyArray_DIM((PyArrayObject *)x_obj, 0);
    double *x = checked(x_obj, "p_x", n, 2), *F = x ? checked(f_obj, "p_F", n, P_F_COLS) : NULL;
    if (!F) return NULL;
    npy_intp dn[2] = {n, 16}, dd[3] = {n, 16, 2};
    PyArrayObject *node = (PyArrayObject *)PyArray_ZEROS(2, dn, NPY_INTP, 0);
    PyArrayObject *w = (PyArrayObject *)PyArray_ZEROS(2, dn, NPY_DOUBLE, 0);
    PyArrayObject *dw = (PyArrayObject *)PyArray_ZEROS(3, dd, NPY_DOUBLE, 0);
    if (!node || !w || !dw) {
        Py_XDECREF(node);
        Py_XDECREF(w);
        Py_XDECREF(dw);
        return NULL;
    }
    mpm_cpdi_weights(&g, x, F, n, (ptrdiff_t *)PyArray_DATA(node), (double *)PyArray_DATA(w),
                     (double *)PyArray_DATA(dw));
    return Py_BuildValue("NNN", node, w, dw);
}

static PyObject *py_shape_weights(PyObject *self, PyObject *args)
{
    PyObject *x_obj, *s;
    mpm_grid g;
    if (!PyArg_ParseTuple(args, "OO!", &x_obj, &PyDict_Type, &s) || parse_grid(s, &g)) return NULL;
    if (!PyArray_Check(x_obj) || PyArray_NDIM((PyArrayObject *)x_obj) != 2) {
        PyErr_SetString(PyExc_ValueError, "p_x must be an (n, 2) array");
        return NULL;
    }
    const npy_intp n = PyArray_DIM((PyArrayObject *)x_obj, 0);
    double *x = checked(x_obj, "p_x", n, 2);
    if (!x) return NULL;
    npy_intp db[2] = {n, 2}, dw[3] = {n, 2, 3};
    PyArrayObject *base = (PyArrayObject *)PyArray_ZEROS(2, db, NPY_INT, 0);
    PyArrayObject *w = (PyArrayObject *)PyArray_ZEROS(3, dw, NPY_DOUBLE, 0);
    PyArrayObject *dwa = (PyArrayObject *)PyArray_ZEROS(3, dw, NPY_DOUBLE, 0);
    if (!base || !w || !dwa) goto fail;
    mpm_shape_weights(&g, x, n, (int *)PyArray_DATA(base), (double *)PyArray_DATA(w),
                      (double *)PyArray_DATA(dwa));
    return Py_BuildValue("NNN", base, w, dwa);
fail:
    Py_XDECREF(base);
    Py_XDECREF(w);
    Py_XDECREF(dwa);
    return NULL;
}

static PyObject *py_p2g(PyObject *self, PyObject *args)
{
    PyObject *ptup, *gn_obj, *gw_obj, *s;
    mpm_grid g;
    mpm_particles p;
    double *g_node, *g_work, gravity;
    int threads;
    if (!PyArg_ParseTuple(args, "OOOO!", &ptup, &gn_obj, &gw_obj, &PyDict_Type, &s)
        || parse_particles(ptup, &p) || parse_grid(s, &g) || parse_threads(s, &threads)
        || get_double(s, "gravity", &gravity)
        || parse_grid_buffers(gn_obj, gw_obj, &g, threads, &g_node, &g_work)
        || check_cpdi(&g, &p, NULL))
        return NULL;
    Py_BEGIN_ALLOW_THREADS mpm_p2g(&g, &p, gravity, g_node, g_work, threads);
    Py_END_ALLOW_THREADS Py_RETURN_NONE;
}

static PyObject *py_grid_update(PyObject *self, PyObject *args)
{
    PyObject *gn_obj, *s;
    mpm_grid g;
    mpm_bc bc;
    double dt, t, *g_node;
    int threads;
    if (!PyArg_ParseTuple(args, "OO!d", &gn_obj, &PyDict_Type, &s, &t) || parse_grid(s, &g)
        || parse_bc(s, &bc) || parse_threads(s, &threads) || get_double(s, "dt", &dt)
        || !(g_node = checked(gn_obj, "g_node", (npy_intp)g.nx * g.ny, G_NF)))
        return NULL;
    bc.gate_y += bc.gate_speed * t;
    Py_BEGIN_ALLOW_THREADS mpm_grid_update(&g, &bc, g_node, dt, threads);
    Py_END_ALLOW_THREADS Py_RETURN_NONE;
}

static PyObject *py_g2p(PyObject *self, PyObject *args)
{
    PyObject *ptup, *gn_obj, *s, *pg_obj = NULL;
    mpm_grid g;
    mpm_material m;
    mpm_bc bc;
    mpm_particles p;
    double dt, flip, *g_node;
    int threads, status, phase = G2P_FULL;
    ptrdiff_t bad = -1;
    if (!PyArg_ParseTuple(args, "OOO!|iO", &ptup, &gn_obj, &PyDict_Type, &s, &phase, &pg_obj)
        || parse_particles(ptup, &p) || parse_grid(s, &g) || parse_material(s, &m)
        || parse_bc(s, &bc) || parse_threads(s, &threads) || get_double(s, "dt", &dt)
        || get_double(s, "flip", &flip)
        || !(g_node = checked(gn_obj, "g_node", (npy_intp)g.nx * g.ny, G_NF))
        || check_cpdi(&g, &p, &m) || (local_state(&m) && parse_fluidity(pg_obj, &m, &p)))
        return NULL;
    if (phase < G2P_FULL || phase > G2P_REMAP_STRAIN) {
        PyErr_SetString(PyExc_ValueError, "g2p: phase must be 0 (full), 1 (move) or 2 (strain)");
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS status =
        mpm_g2p(&g, &m, &bc, &p, g_node, dt, flip, threads, &bad, phase);
    Py_END_ALLOW_THREADS return Py_BuildValue("in", status, (Py_ssize_t)bad);
}

static PyObject *py_stress_update(PyObject *self, PyObject *args)
{
    PyObject *s_obj, *l_obj, *h_obj, *r_obj, *s, *pg_obj = NULL, *dmu_obj = NULL;
    mpm_material m;
    double dt;
    if (!PyArg_ParseTuple(args, "OOOOO!|OO", &s_obj, &l_obj, &h_obj, &r_obj, &PyDict_Type, &s,
                          &pg_obj, &dmu_obj)
        || parse_material(s, &m) || get_double(s, "dt", &dt))
        return NULL;
    if (!PyArray_Check(s_obj) || PyArray_NDIM((PyArrayObject *)s_obj) != 2) {
        PyErr_SetString(PyExc_ValueError, "stress must be an (n, 4) array");
        return NULL;
    }
    const npy_intp n = PyArray_DIM((PyArrayObject *)s_obj, 0);
    double *st = checked(s_obj, "stress", n, 4), *L, *hoop, *rho;
    mpm_particles pg = {.n = n, .g = NULL}; /* the hysteretic state, when the model has one */
    if (!st || !(L = checked(l_obj, "L", n, 4)) || !(hoop = checked(h_obj, "hoop_rate", n, 0))
        || !(rho = checked(r_obj, "rho", n, 0))
        || (local_state(&m) && parse_fluidity(pg_obj, &m, &pg)))
        return NULL;
    /* the layer-depth friction of each particle (constitutive.h 9.), when given */
    double *dmu = NULL;
    if (m.depth_friction && dmu_obj != NULL && dmu_obj != Py_None
        && !(dmu = checked(dmu_obj, "p_dmu", n, 0)))
        return NULL;
    double *g_state = pg.g;
    Py_BEGIN_ALLOW_THREADS for (npy_intp i = 0; i < n; i++)
        mpm_stress_update(&m, st + 4 * i, L + 4 * i, hoop[i], rho[i], dt,
                          g_state ? g_state + i : NULL, dmu ? dmu[i] : 0.0);
    Py_END_ALLOW_THREADS Py_RETURN_NONE;
}

static PyObject *py_pressure_average(PyObject *self, PyObject *args)
{
    PyObject *ptup, *s;
    mpm_grid g;
    mpm_material m;
    mpm_particles p;
    int threads;
    if (!PyArg_ParseTuple(args, "OO!", &ptup, &PyDict_Type, &s) || parse_particles(ptup, &p)
        || parse_grid(s, &g) || parse_material(s, &m) || parse_threads(s, &threads))
        return NULL;
    if (threads > 256) threads = 256;
    double *c_work =
        PyMem_RawMalloc(sizeof(double) * P_WORK * (size_t)g.nx * (size_t)g.ny * (size_t)threads);
    if (c_work == NULL) return PyErr_NoMemory();
    mpm_box tbox[256], bbox[256 * MPM_BLOCKS];
    ptrdiff_t bad = -1;
    int status;
    Py_BEGIN_ALLOW_THREADS status = mpm_check_inside(&g, &p, &bad);
    if (status == STATUS_OK) {
        mpm_particle_boxes(&g, &p, threads, tbox, bbox);
        mpm_pressure_average(&g, &m, &p, c_work, threads, tbox);
    }
    Py_END_ALLOW_THREADS PyMem_RawFree(c_work);
    if (status != STATUS_OK) {
        PyErr_Format(PyExc_ValueError, "particle %zd is not inside the grid", (Py_ssize_t)bad);
        return NULL;
    }
    Py_RETURN_NONE;
}

/* depth_friction(particles, settings, p_dmu (n,)): the layer-depth friction of each particle
 * (depth.c) into p_dmu, for the tests */
static PyObject *py_depth_friction(PyObject *self, PyObject *args)
{
    PyObject *ptup, *s, *dmu_obj;
    mpm_grid g;
    mpm_material m;
    mpm_bc bc;
    mpm_particles p;
    int threads;
    if (!PyArg_ParseTuple(args, "OO!O", &ptup, &PyDict_Type, &s, &dmu_obj)
        || parse_particles(ptup, &p) || parse_grid(s, &g) || parse_material(s, &m)
        || parse_bc(s, &bc) || parse_threads(s, &threads))
        return NULL;
    if (!m.depth_friction) {
        PyErr_SetString(PyExc_ValueError, "the settings have no layer-depth friction (df_rise)");
        return NULL;
    }
    if ((p.dmu = checked(dmu_obj, "p_dmu", p.n, 0)) == NULL) return NULL;
    if (threads > 256) threads = 256;
    double *top = PyMem_RawMalloc(sizeof(double) * (size_t)g.nx * (size_t)threads);
    if (top == NULL) return PyErr_NoMemory();
    Py_BEGIN_ALLOW_THREADS mpm_depth_friction(&g, &m, &bc, &p, top, threads);
    Py_END_ALLOW_THREADS PyMem_RawFree(top);
    Py_RETURN_NONE;
}

/* cloud_components(p_x (n, 2) float64, r) -> (labels (n,) intp, n_components); ValueError
 * for bad input, OverflowError for a cloud wider than 1e9 link distances */
static PyObject *py_cloud_components(PyObject *self, PyObject *args)
{
    PyObject *x_obj;
    double r;
    if (!PyArg_ParseTuple(args, "Od", &x_obj, &r)) return NULL;
    if (!(r > 0.0) || !isfinite(r)) {
        PyErr_SetString(PyExc_ValueError, "r must be a positive finite distance");
        return NULL;
    }
    PyArrayObject *xa =
        (PyArrayObject *)PyArray_FROMANY(x_obj, NPY_DOUBLE, 0, 0, NPY_ARRAY_IN_ARRAY);
    if (xa == NULL) return NULL;
    if (PyArray_NDIM(xa) != 2 || PyArray_DIM(xa, 1) != 2) {
        Py_DECREF(xa);
        PyErr_SetString(PyExc_ValueError, "p_x must be an (n, 2) array");
        return NULL;
    }
    npy_intp n = PyArray_DIM(xa, 0);
    PyArrayObject *labels = (PyArrayObject *)PyArray_ZEROS(1, &n, NPY_INTP, 0);
    if (labels == NULL) {
        Py_DECREF(xa);
        return NULL;
    }
    ptrdiff_t count = 0;
    int status;
    Py_BEGIN_ALLOW_THREADS status = mpm_cloud_components((const double *)PyArray_DATA(xa), n, r,
                                                         (ptrdiff_t *)PyArray_DATA(labels), &count);
    Py_END_ALLOW_THREADS Py_DECREF(xa);
    if (status != 0) {
        Py_DECREF(labels);
        if (status == STATUS_NO_MEMORY) return PyErr_NoMemory();
        if (status == STATUS_NONFINITE)
            PyErr_SetString(PyExc_ValueError, "p_x holds a non-finite position");
        else
            PyErr_SetString(PyExc_OverflowError, "the cloud spans more than 1e9 link distances");
        return NULL;
    }
    return Py_BuildValue("Nn", labels, (Py_ssize_t)count);
}

/* band_blocks(particles, settings): which scatter mpm_advance's P2G takes for particles in
 * this order on settings["threads"] threads (mpm_p2g_bands) */
static PyObject *py_band_blocks(PyObject *self, PyObject *args)
{
    PyObject *ptup, *s;
    mpm_grid g;
    mpm_particles p;
    int threads;
    if (!PyArg_ParseTuple(args, "OO!", &ptup, &PyDict_Type, &s) || parse_particles(ptup, &p)
        || parse_grid(s, &g) || parse_threads(s, &threads))
        return NULL;
    if (threads > 256) threads = 256;
    if (threads < 1) threads = 1;
    mpm_box tbox[256], bbox[256 * MPM_BLOCKS];
    mpm_particle_boxes(&g, &p, threads, tbox, bbox);
    return PyLong_FromLong(mpm_p2g_bands(&p, threads, bbox));
}

/* fluidity_update(particles, p_g, settings) -> CG iterations: the NGF step on particles that
 * hold their trial stress (fluidity.c), in place */
static PyObject *py_fluidity_update(PyObject *self, PyObject *args)
{
    PyObject *ptup, *pg_obj, *s;
    mpm_grid g;
    mpm_material m;
    mpm_particles p;
    double dt;
    int threads, it;
    if (!PyArg_ParseTuple(args, "OOO!", &ptup, &pg_obj, &PyDict_Type, &s)
        || parse_particles(ptup, &p) || parse_grid(s, &g) || parse_material(s, &m)
        || parse_threads(s, &threads) || get_double(s, "dt", &dt))
        return NULL;
    m.model = MODEL_NONLOCAL;
    if (check_cpdi(&g, &p, &m) || parse_fluidity(pg_obj, &m, &p)) return NULL;
    if (PyDict_GetItemString(s, "base") != NULL) { /* the base, for the dynamic form's g = 0 */
        mpm_bc bc;
        if (parse_bc(s, &bc)) return NULL;
        nonlocal_base_row(&g, &bc, &m);
    }
    double *work = malloc(sizeof(double) * mpm_fluidity_work_size(&g, p.n, threads));
    if (work == NULL) return PyErr_NoMemory();
    work[0] = 0.0; /* the warm start from p_g */
    Py_BEGIN_ALLOW_THREADS it = mpm_fluidity_update(&g, &m, &p, dt, work, threads);
    Py_END_ALLOW_THREADS free(work);
    return PyLong_FromLong(it);
}

/* fluidity_solve(V, R, F, g, settings, k, tol, maxit) -> (iterations, relative residual): the
 * nodal NGF system on the whole grid (fluidity.c), g (nx*ny,) the start and the answer */
static PyObject *py_fluidity_solve(PyObject *self, PyObject *args)
{
    PyObject *v_obj, *r_obj, *f_obj, *g_obj, *s;
    mpm_grid g;
    double k, tol, res = 0.0, *V, *R, *F, *gs;
    int maxit, threads, it;
    if (!PyArg_ParseTuple(args, "OOOOO!ddi", &v_obj, &r_obj, &f_obj, &g_obj, &PyDict_Type, &s, &k,
                          &tol, &maxit)
        || parse_grid(s, &g) || parse_threads(s, &threads))
        return NULL;
    const npy_intp nn = (npy_intp)g.nx * g.ny;
    if (!(V = checked(v_obj, "V", nn, 0)) || !(R = checked(r_obj, "R", nn, 0))
        || !(F = checked(f_obj, "F", nn, 0)) || !(gs = checked(g_obj, "g", nn, 0)))
        return NULL;
    double *work = malloc(sizeof(double) * (size_t)nn * FL_SOLVE);
    if (work == NULL) return PyErr_NoMemory();
    Py_BEGIN_ALLOW_THREADS it = mpm_fluidity_solve(&g, box_full(&g), V, R, F, NULL, k, -1, gs, work,
                                                   tol, maxit, &res, threads);
    Py_END_ALLOW_THREADS free(work);
    return Py_BuildValue("id", it, res);
}

/* fluidity_stats() -> (steps, iterations, most in a step) since the last call, then reset */
static PyObject *py_fluidity_stats(PyObject *self, PyObject *args)
{
    PyObject *out =
        Py_BuildValue("lll", mpm_fluidity_stats[0], mpm_fluidity_stats[1], mpm_fluidity_stats[2]);
    mpm_fluidity_stats[0] = mpm_fluidity_stats[1] = mpm_fluidity_stats[2] = 0;
    return out;
}

static PyMethodDef methods[] = {
    {"fluidity_update", py_fluidity_update, METH_VARARGS,
     "fluidity_update(particles, p_g, settings) -> CG iterations (NGF step on trial stresses)"},
    {"fluidity_solve", py_fluidity_solve, METH_VARARGS,
     "fluidity_solve(V, R, F, g, settings, k, tol, maxit) -> (iterations, residual)"},
    {"fluidity_stats", py_fluidity_stats, METH_NOARGS,
     "fluidity_stats() -> (steps, CG iterations, most in one step) since the last call"},
    {"advance", py_advance, METH_VARARGS,
     "advance(particles, g_node, g_work, settings, t0, n_steps[, p_g]) -> (status, steps_done, "
     "bad, ke_max: the largest grid kinetic energy of the steps); p_g (n,) the nonlocal model's "
     "fluidity"},
    {"cpdi_weights", py_cpdi_weights, METH_VARARGS,
     "cpdi_weights(p_x, p_F, settings) -> (node (n,16) flat index, w (n,16), dw (n,16,2)): "
     "CPDI1's corner-by-corner shares of S_Ip and grad S_Ip (mpm/src/shape.c)"},
    {"shape_weights", py_shape_weights, METH_VARARGS,
     "shape_weights(p_x, settings) -> (base (n,2) int, w (n,2,3), dw (n,2,3))"},
    {"p2g", py_p2g, METH_VARARGS, "p2g(particles, g_node, g_work, settings) in place"},
    {"grid_update", py_grid_update, METH_VARARGS, "grid_update(g_node, settings, t) in place"},
    {"g2p", py_g2p, METH_VARARGS,
     "g2p(particles, g_node, settings[, phase[, p_g]]) -> (status, bad) (p_g: the hysteretic "
     "mu(I)'s state, required with it)"},
    {"depth_friction", py_depth_friction, METH_VARARGS,
     "depth_friction(particles, settings, p_dmu) in place: each particle's layer-depth friction "
     "(mpm/src/depth.c)"},
    {"stress_update", py_stress_update, METH_VARARGS,
     "stress_update(stress (n,4), L (n,4), hoop_rate (n,), rho (n,), settings[, p_g (n,)[, "
     "p_dmu (n,)]]) in place (p_g: the hysteretic mu(I)'s state, required with it; p_dmu: the "
     "layer-depth friction of each particle)"},
    {"cloud_components", py_cloud_components, METH_VARARGS,
     "cloud_components(p_x, r) -> (labels, n): components of points linked at distance <= r"},
    {"band_blocks", py_band_blocks, METH_VARARGS,
     "band_blocks(particles, settings) -> blocks per band of the two-colour P2G, 0: private grids"},
    {"pressure_average", py_pressure_average, METH_VARARGS,
     "pressure_average(particles, settings): the linear-fit cell pressure, in place"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moduledef = {PyModuleDef_HEAD_INIT, "_core",
                                       "Plain-C MPM kernels (see mpm/src).", -1, methods};

PyMODINIT_FUNC PyInit__core(void)
{
    import_array();
    PyObject *mod = PyModule_Create(&moduledef);
    if (!mod) return NULL;
    if (PyModule_AddIntConstant(mod, "G_NF", G_NF) < 0) goto fail;
// clang-format off
#define MPM_EXPORT_CODE(name, value) \
    if (PyModule_AddIntConstant(mod, #name, name) < 0) goto fail;
    MPM_ALL_CODES(MPM_EXPORT_CODE)
#undef MPM_EXPORT_CODE
    // clang-format on
    if (PyModule_AddIntConstant(mod, "G2P_REMAP_MOVE", G2P_REMAP_MOVE) < 0) goto fail;
    if (PyModule_AddIntConstant(mod, "G2P_REMAP_STRAIN", G2P_REMAP_STRAIN) < 0) goto fail;
    return mod;
fail:
    Py_DECREF(mod);
    return NULL;
}
