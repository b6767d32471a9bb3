/* The compensation loop compiled: the fast path of gaitfix.compensation.loop.feedforward.run_loop.
 *
 * Takenaka 2009, Sec. IV A-C (FF-1, FF-2, FF-3; Eq. 1, 4, 6-8, 13-14, Fig. 9-10), run per sample
 * over both planes: what gaitfix.compensation.loop.reference computes with the models' objects
 * (PlaneState, Stabilizer, the variants' limiters, the 2-D limiter's geometry of
 * gaitfix.geometry.nearest), min and max with Python's tie and NaN rules. tests/compensation/loop/test_compiled.py
 * compares the two with the tolerances of tests/tolerances.py (LOOP_*, and LIMITER_* where the 2-D
 * limiter binds).
 *
 * Entry point: run(params, inputs, index, vertices, offsets, areas, state, out, variant,
 *                  snapshot, snapshot_state, stop) -> status
 *   params    15 doubles: dt, dt2, m_p, h, I (sagittal), m_p, h, I (lateral), k_p, k_d, k_i,
 *             k_theta, k_rate, max_pendulum, max_flywheel
 *   inputs    13 x N doubles, rows fz, g, m_p g (s, l), mu fz, M_err (s, l), M_base (s, l),
 *             F (s, l), desired ZMP (s, l)
 *   index     N int64: the sample's polygon, -1 where not supported (no limits)
 *   vertices  2 V doubles, the polygons' vertices (x, y) one polygon after the other, counter-clockwise
 *   offsets   P + 1 int64: polygon i's vertices are offsets[i] ... offsets[i + 1] - 1
 *   areas     P doubles: twice the area of each polygon (limits.polygon_shape)
 *   state     12 doubles: (previous, current, integral) of the sagittal and
 *             lateral pendulums, then of the sagittal and lateral flywheels
 *   out       8 x N doubles written: x_s, x_l, theta_s, theta_l, M_s, M_l, F_s, F_l
 *   variant   the variant's code (gaitfix.compensation.loop.variants): 1 FF-1, 2 FF-2, 3 FF-3
 *   snapshot  the sample before which the state is copied to snapshot_state (N: after the last;
 *             -1: none)
 *   stop      8 doubles written where the loop stops before the last sample: the sample k, the
 *             plane (0 sagittal, 1 lateral), the model (0 pendulum, 1 flywheel) and its value after
 *             k (status 1), then k's asked F_s, M_s, F_l, M_l (status 2)
 *   status    0 done; 1 a model went beyond its bound after sample k (out written up to k);
 *             2 the limiter rejected sample k's inputs (out written up to k - 1).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

static inline double py_min(double a, double b) { return b < a ? b : a; } /* min(a, b) */
static inline double py_max(double a, double b) { return b > a ? b : a; } /* max(a, b) */
static inline double clamp(double value, double low, double high) {
    return value < low ? low : value > high ? high : value; /* limiter._clamp */
}

typedef struct {
    const double *vertices; /* (count, 2), counter-clockwise */
    Py_ssize_t count;
    double area2; /* limits.polygon_shape */
} Polygon;

/* nearest.contains */
static int contains(const double *v, Py_ssize_t count, double area2, double x, double y) {
    if (!(area2 > 0.0)) return 0;
    for (Py_ssize_t i = 0; i < count; i++) {
        const double *a = v + 2 * i, *b = v + 2 * ((i + 1) % count);
        if ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) < 0.0) return 0;
    }
    return 1;
}

/* nearest._project */
static double project(double ax, double ay, double dx, double dy, double x, double y) {
    double length2 = dx * dx + dy * dy;
    if (!(length2 > 0.0)) return 0.0;
    double t = ((x - ax) * dx + (y - ay) * dy) / length2;
    return t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
}

/* nearest.nearest_point */
static void nearest_point(const double *v, Py_ssize_t count, double area2, double x, double y, double *qx,
                          double *qy) {
    *qx = x;
    *qy = y;
    if (contains(v, count, area2, x, y)) return;
    double best = INFINITY;
    for (Py_ssize_t i = 0; i < count; i++) {
        const double *a = v + 2 * i, *b = v + 2 * ((i + 1) % count);
        double dx = b[0] - a[0], dy = b[1] - a[1];
        double t = project(a[0], a[1], dx, dy, x, y);
        double px = a[0] + t * dx, py = a[1] + t * dy;
        double d2 = (px - x) * (px - x) + (py - y) * (py - y);
        if (d2 < best) {
            best = d2;
            *qx = px;
            *qy = py;
        }
    }
}


/* limits.friction_boxes */
static void friction_boxes(double force_s, double force_l, double mu_fz, double *half_s, double *half_l) {
    double norm = sqrt(force_s * force_s + force_l * force_l);
    if (norm == 0.0) {
        *half_s = *half_l = mu_fz * sqrt(0.5);
        return;
    }
    *half_s = mu_fz * fabs(force_s) / norm;
    *half_l = mu_fz * fabs(force_l) / norm;
}

/* limiter.limit_force: 0 where it rejects its inputs */
static int limit_force(double *force, double force_min, double force_max) {
    if (!(force_min <= force_max) || *force != *force) return 0;
    *force = *force < force_min ? force_min : *force > force_max ? force_max : *force;
    return 1;
}

/* limiter.limit_support: 0 where it rejects its inputs */
static int limit_support(double *f_s, double *m_s, double *f_l, double *m_l, double h_s, double h_l, double fz,
                         double mu_fz, double p_s, double p_l, const Polygon *polygon) {
    if (!(isfinite(*f_s) && isfinite(*m_s) && isfinite(*f_l) && isfinite(*m_l))) return 0;
    if (!(0.0 <= mu_fz && mu_fz < INFINITY)) return 0;
    double half_s, half_l;
    friction_boxes(*f_s, *f_l, mu_fz, &half_s, &half_l);
    double g_s = *f_s < -half_s ? -half_s : *f_s > half_s ? half_s : *f_s;
    double g_l = *f_l < -half_l ? -half_l : *f_l > half_l ? half_l : *f_l;
    if (g_s != *f_s) *m_s = *m_s + h_s * (g_s - *f_s);
    if (g_l != *f_l) *m_l = *m_l + h_l * (g_l - *f_l);
    *f_s = g_s;
    *f_l = g_l;
    double z_s = p_s - *m_s / fz, z_l = p_l - *m_l / fz;
    const double desired[2] = {p_s, p_l};
    const double *v = polygon->count > 0 ? polygon->vertices : desired;
    Py_ssize_t count = polygon->count > 0 ? polygon->count : 1;
    double near_s, near_l;
    nearest_point(v, count, polygon->area2, z_s, z_l, &near_s, &near_l);
    if (near_s != z_s) *m_s = (p_s - near_s) * fz;
    if (near_l != z_l) *m_l = (p_l - near_l) * fz;
    return 1;
}

/* A buffer of `count` items of `size` bytes, or a ValueError naming it. */
static int sized(Py_buffer *buffer, Py_ssize_t count, Py_ssize_t size, const char *name) {
    if (buffer->len != count * size) {
        PyErr_Format(PyExc_ValueError, "%s: %zd bytes, expected %zd", name, buffer->len, count * size);
        return 0;
    }
    return 1;
}

static int run_samples(const double *params, const double *inputs, const int64_t *index, const Polygon *polygons,
                       const double *state, double *out, Py_ssize_t n, int variant, Py_ssize_t snapshot,
                       double *snapshot_state, double *stop) {
    const double dt = params[0], dt2 = params[1];
    const double m_p_s = params[2], h_s = params[3], inertia_s = params[4];
    const double m_p_l = params[5], h_l = params[6], inertia_l = params[7];
    const double k_p = params[8], k_d = params[9], k_i = params[10], k_theta = params[11], k_rate = params[12];
    const double max_pendulum = params[13], max_flywheel = params[14];
    const double neg_mph_s = -m_p_s * h_s, neg_mph_l = -m_p_l * h_l, neg_inertia_s = -inertia_s,
                 neg_inertia_l = -inertia_l;
    const int ff2 = variant == 2, ff3 = variant == 3;
    double xp_s = state[0], x_s = state[1], xi_s = state[2], xp_l = state[3], x_l = state[4], xi_l = state[5];
    double wp_s = state[6], w_s = state[7], wi_s = state[8], wp_l = state[9], w_l = state[10], wi_l = state[11];
    int status = 0;
    Py_ssize_t k;
    for (k = 0; k < n; k++) {
        if (k == snapshot) {
            double now[12] = {xp_s, x_s, xi_s, xp_l, x_l, xi_l, wp_s, w_s, wi_s, wp_l, w_l, wi_l};
            memcpy(snapshot_state, now, sizeof now);
        }
        const double fz = inputs[k], g_k = inputs[n + k], mg_s = inputs[2 * n + k], mg_l = inputs[3 * n + k];
        const double mu_fz = inputs[4 * n + k], e_s = inputs[5 * n + k], e_l = inputs[6 * n + k];
        const double b_s = inputs[7 * n + k], b_l = inputs[8 * n + k];
        const double force_s = inputs[9 * n + k], force_l = inputs[10 * n + k];
        const double p_s = inputs[11 * n + k], p_l = inputs[12 * n + k];
        const Polygon *polygon = index[k] < 0 ? NULL : polygons + index[k];
        out[k] = x_s;
        out[n + k] = x_l;
        out[2 * n + k] = w_s;
        out[3 * n + k] = w_l;

        /* stabilisers, with backward rates */
        double mgx_s = mg_s * x_s, mgx_l = mg_l * x_l;
        double stab_s = neg_mph_s * (k_p * x_s + k_d * ((x_s - xp_s) / dt) + k_i * xi_s) - mgx_s;
        double stab_l = neg_mph_l * (k_p * x_l + k_d * ((x_l - xp_l) / dt) + k_i * xi_l) - mgx_l;
        double wheel_s = 0.0, wheel_l = 0.0;
        if (ff3) {
            wheel_s = neg_inertia_s * (k_theta * w_s + k_rate * ((w_s - wp_s) / dt));
            wheel_l = neg_inertia_l * (k_theta * w_l + k_rate * ((w_l - wp_l) / dt));
        }
        double bias_s = force_s + (mgx_s - e_s) / h_s; /* Eq. 6 */
        double bias_l = force_l + (mgx_l - e_l) / h_l;
        double f_s = stab_s / h_s + bias_s, f_l = stab_l / h_l + bias_l; /* Eq. 7 */
        double m_s = b_s + stab_s + wheel_s, m_l = b_l + stab_l + wheel_l; /* Fig. 9 */

        const double asked[4] = {f_s, m_s, f_l, m_l};
        if (ff3) { /* Fig. 10 (limiter.limit_support) */
            if (polygon == NULL) {
                f_s = m_s = f_l = m_l = 0.0;
            } else if (!limit_support(&f_s, &m_s, &f_l, &m_l, h_s, h_l, fz, mu_fz, p_s, p_l, polygon)) {
                status = 2;
            }
        } else if (ff2) { /* Eq. 8 */
            double half_s = 0.0, half_l = 0.0;
            if (polygon != NULL) friction_boxes(f_s, f_l, mu_fz, &half_s, &half_l);
            if (!limit_force(&f_s, -half_s, half_s) || !limit_force(&f_l, -half_l, half_l)) status = 2;
        }
        if (status == 2) {
            stop[0] = (double)k;
            memcpy(stop + 4, asked, sizeof asked);
            break;
        }

        stab_s = h_s * (f_s - bias_s); /* Eq. 8: M_pend_stab_ltd */
        stab_l = h_l * (f_l - bias_l);
        if (ff3) { /* Eq. 14: M_wheel_stab_ltd */
            wheel_s = m_s - b_s - stab_s;
            wheel_l = m_l - b_l - stab_l;
        } else {
            wheel_s = wheel_l = 0.0;
        }
        out[4 * n + k] = b_s + stab_s + wheel_s; /* Eq. 13 */
        out[5 * n + k] = b_l + stab_l + wheel_l;
        out[6 * n + k] = f_s;
        out[7 * n + k] = f_l;

        /* Eq. 1, 4 (M_pend = M_pend_stab_ltd - M_err), stepped to k + 1 */
        double next = 2.0 * x_s - xp_s + dt2 * ((g_k * x_s + (stab_s - e_s) / m_p_s) / h_s);
        xi_s += x_s * dt;
        xp_s = x_s;
        x_s = next;
        next = 2.0 * x_l - xp_l + dt2 * ((g_k * x_l + (stab_l - e_l) / m_p_l) / h_l);
        xi_l += x_l * dt;
        xp_l = x_l;
        x_l = next;
        next = 2.0 * w_s - wp_s + dt2 * (wheel_s / inertia_s);
        wi_s += w_s * dt;
        wp_s = w_s;
        w_s = next;
        next = 2.0 * w_l - wp_l + dt2 * (wheel_l / inertia_l);
        wi_l += w_l * dt;
        wp_l = w_l;
        w_l = next;

        const double models[4] = {x_s, w_s, x_l, w_l}, bounds[2] = {max_pendulum, max_flywheel};
        for (int i = 0; i < 4; i++) {
            if (!(-bounds[i % 2] <= models[i] && models[i] <= bounds[i % 2])) { /* NaN fails too */
                const double where[4] = {(double)k, (double)(i / 2), (double)(i % 2), models[i]};
                memcpy(stop, where, sizeof where);
                status = 1;
                break;
            }
        }
        if (status) break;
    }
    if (status == 0 && snapshot == n) {
        double now[12] = {xp_s, x_s, xi_s, xp_l, x_l, xi_l, wp_s, w_s, wi_s, wp_l, w_l, wi_l};
        memcpy(snapshot_state, now, sizeof now);
    }
    return status;
}

static PyObject *run(PyObject *Py_UNUSED(module), PyObject *args) {
    Py_buffer params, inputs, index, vertices, offsets, areas, state, out, snapshot_state, stop;
    int variant;
    Py_ssize_t snapshot;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*w*inw*w*", &params, &inputs, &index, &vertices, &offsets, &areas,
                          &state, &out, &variant, &snapshot, &snapshot_state, &stop))
        return NULL;
    Py_buffer *all[] = {&params, &inputs, &index, &vertices, &offsets, &areas, &state, &out, &snapshot_state, &stop};
    PyObject *result = NULL;
    Polygon *polygons = NULL;
    Py_ssize_t n = index.len / (Py_ssize_t)sizeof(int64_t), count = offsets.len / (Py_ssize_t)sizeof(int64_t) - 1;
    if (!(sized(&params, 15, sizeof(double), "params") && sized(&inputs, 13 * n, sizeof(double), "inputs")
          && sized(&index, n, sizeof(int64_t), "index") && count >= 0
          && sized(&areas, count, sizeof(double), "areas") && sized(&state, 12, sizeof(double), "state")
          && sized(&out, 8 * n, sizeof(double), "out")
          && sized(&snapshot_state, 12, sizeof(double), "snapshot_state") && sized(&stop, 8, sizeof(double), "stop")))
        goto done;
    if (variant < 1 || variant > 3) {
        PyErr_Format(PyExc_ValueError, "variant %d; valid: 1, 2, 3", variant);
        goto done;
    }
    const int64_t *first = offsets.buf, *which = index.buf;
    const double *area = areas.buf;
    Py_ssize_t vertex_count = vertices.len / (Py_ssize_t)(2 * sizeof(double));
    polygons = PyMem_Calloc(count > 0 ? count : 1, sizeof(Polygon));
    if (polygons == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    for (Py_ssize_t i = 0; i < count; i++) {
        if (first[i] < 0 || first[i + 1] < first[i] || first[i + 1] > vertex_count) {
            PyErr_Format(PyExc_ValueError, "offsets[%zd]: polygon outside the %zd vertices", i, vertex_count);
            goto done;
        }
        polygons[i] = (Polygon){(const double *)vertices.buf + 2 * first[i], first[i + 1] - first[i],
                                area[i]};
    }
    for (Py_ssize_t k = 0; k < n; k++) {
        if (which[k] >= count) {
            PyErr_Format(PyExc_ValueError, "index[%zd] = %lld: beyond the %zd polygons", k, (long long)which[k], count);
            goto done;
        }
    }
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = run_samples(params.buf, inputs.buf, which, polygons, state.buf, out.buf, n, variant, snapshot,
                         snapshot_state.buf, stop.buf);
    Py_END_ALLOW_THREADS
    result = PyLong_FromLong(status);
done:
    PyMem_Free(polygons);
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) PyBuffer_Release(all[i]);
    return result;
}

static PyMethodDef methods[] = {
    {"run", run, METH_VARARGS, "The compensation loop over N samples (see the module's C source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, .m_name = "_loop", .m_doc = "gaitfix.compensation.loop.feedforward's loop, compiled (its fast path).",
    .m_size = -1, .m_methods = methods,
};

PyMODINIT_FUNC PyInit__loop(void) { return PyModule_Create(&module); }
