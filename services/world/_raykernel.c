/* Ray casting kernel for the world's sensors: the same maths as raycast.py's
 * numpy reference implementation, without numpy's per-call overhead (a dozen
 * numpy calls cost ~100 us on a small VM; this costs ~2 us for 20 rays).
 *
 * cast(rays, segments, seg_ids, circles, circle_ids, max_range, out_dist, out_id)
 *   rays      float64 (R, 4): ox, oy, ux, uy (unit direction)
 *   segments  float64 (N, 4): x1, y1, x2, y2;   seg_ids int64 (N)
 *   circles   float64 (C, 3): cx, cy, radius;   circle_ids int64 (C)
 *   out_dist  float64 (R): distance to the first hit, max_range if none
 *   out_id    int64 (R): id of the first hit, -1 if none
 *
 * place(x, y, heading, local, out_rays)
 *   local float64 (R, 3): lx, ly, angle (rad) in the robot frame -> out_rays (R, 4)
 *
 * overlap(x, y, heading, x0, x1, y0, y1, polys, poly_bits, circles, circle_bits) -> int
 *   the rectangle [x0, x1] x [y0, y1] of the robot frame at pose (x, y, heading)
 *   against convex quads polys float64 (P, 8) and circles (C, 3); returns the OR of
 *   the category bits (int64) of every shape it overlaps (separating-axis test).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

static int get(PyObject *obj, Py_buffer *view, int writable, Py_ssize_t itemsize, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    if (view->itemsize != itemsize) {
        PyErr_Format(PyExc_TypeError, "%s: expected items of %zd bytes", name, itemsize);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *cast(PyObject *self, PyObject *args) {
    PyObject *o_rays, *o_segs, *o_sids, *o_circ, *o_cids, *o_dist, *o_id;
    double max_range;
    if (!PyArg_ParseTuple(args, "OOOOOdOO", &o_rays, &o_segs, &o_sids, &o_circ, &o_cids,
                          &max_range, &o_dist, &o_id))
        return NULL;
    Py_buffer b[7];
    PyObject *objs[7] = {o_rays, o_segs, o_sids, o_circ, o_cids, o_dist, o_id};
    const int writable[7] = {0, 0, 0, 0, 0, 1, 1};
    const Py_ssize_t sizes[7] = {8, 8, 8, 8, 8, 8, 8};
    const char *names[7] = {"rays", "segments", "seg_ids", "circles", "circle_ids", "out_dist", "out_id"};
    int got = 0;
    for (; got < 7; got++)
        if (get(objs[got], &b[got], writable[got], sizes[got], names[got]) < 0) goto fail;
    {
        const double *rays = b[0].buf, *segs = b[1].buf, *circ = b[3].buf;
        const long long *sids = b[2].buf, *cids = b[4].buf;
        double *dist = b[5].buf;
        long long *ids = b[6].buf;
        Py_ssize_t nr = b[0].len / 32, ns = b[1].len / 32, nc = b[3].len / 24;
        if (b[5].len / 8 < nr || b[6].len / 8 < nr || b[2].len / 8 < ns || b[4].len / 8 < nc) {
            PyErr_SetString(PyExc_ValueError, "output or id buffers too short");
            goto fail;
        }
        for (Py_ssize_t r = 0; r < nr; r++) {
            double ox = rays[4 * r], oy = rays[4 * r + 1], ux = rays[4 * r + 2], uy = rays[4 * r + 3];
            double best = INFINITY;
            long long best_id = -1;
            for (Py_ssize_t k = 0; k < ns; k++) {
                double px = segs[4 * k], py = segs[4 * k + 1];
                double dx = segs[4 * k + 2] - px, dy = segs[4 * k + 3] - py;
                double den = ux * dy - uy * dx;
                if (fabs(den) < 1e-12) continue;
                double qx = px - ox, qy = py - oy;
                double s = (qx * dy - qy * dx) / den;
                double t = (qx * uy - qy * ux) / den;
                if (s >= 0.0 && t >= 0.0 && t <= 1.0 && s < best) { best = s; best_id = sids[k]; }
            }
            for (Py_ssize_t k = 0; k < nc; k++) {
                double qx = circ[3 * k] - ox, qy = circ[3 * k + 1] - oy, rad = circ[3 * k + 2];
                double bb = qx * ux + qy * uy;
                double cc = qx * qx + qy * qy - rad * rad;
                double disc = bb * bb - cc;
                if (disc < 0.0) continue;
                double root = sqrt(disc);
                if (bb + root < 0.0) continue;
                double s = cc <= 0.0 ? 0.0 : bb - root;
                if (s < best) { best = s; best_id = cids[k]; }
            }
            if (best > max_range) { best = max_range; best_id = -1; }
            dist[r] = best;
            ids[r] = best_id;
        }
    }
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    Py_RETURN_NONE;
fail:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    return NULL;
}

static PyObject *place(PyObject *self, PyObject *args) {
    double x, y, h;
    PyObject *o_local, *o_out;
    if (!PyArg_ParseTuple(args, "dddOO", &x, &y, &h, &o_local, &o_out)) return NULL;
    Py_buffer loc, out;
    if (get(o_local, &loc, 0, 8, "local") < 0) return NULL;
    if (get(o_out, &out, 1, 8, "out_rays") < 0) { PyBuffer_Release(&loc); return NULL; }
    Py_ssize_t n = loc.len / 24;
    if (out.len / 32 < n) {
        PyBuffer_Release(&loc); PyBuffer_Release(&out);
        PyErr_SetString(PyExc_ValueError, "out_rays too short");
        return NULL;
    }
    const double *l = loc.buf;
    double *o = out.buf, c = cos(h), s = sin(h);
    for (Py_ssize_t i = 0; i < n; i++) {
        o[4 * i] = x + l[3 * i] * c - l[3 * i + 1] * s;
        o[4 * i + 1] = y + l[3 * i] * s + l[3 * i + 1] * c;
        o[4 * i + 2] = cos(h + l[3 * i + 2]);
        o[4 * i + 3] = sin(h + l[3 * i + 2]);
    }
    PyBuffer_Release(&loc); PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

/* Does the quad q (4 points, robot frame) overlap the box [x0,x1]x[y0,y1]? */
static int quad_overlaps(const double *q, double x0, double x1, double y0, double y1) {
    double minx = q[0], maxx = q[0], miny = q[1], maxy = q[1];
    for (int i = 1; i < 4; i++) {
        minx = fmin(minx, q[2 * i]); maxx = fmax(maxx, q[2 * i]);
        miny = fmin(miny, q[2 * i + 1]); maxy = fmax(maxy, q[2 * i + 1]);
    }
    if (maxx <= x0 || minx >= x1 || maxy <= y0 || miny >= y1) return 0;
    const double bx[4] = {x0, x1, x1, x0}, by[4] = {y0, y0, y1, y1};
    for (int i = 0; i < 4; i++) {
        int j = (i + 1) % 4;
        double nx = q[2 * j + 1] - q[2 * i + 1], ny = q[2 * i] - q[2 * j];
        double qmin = INFINITY, qmax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
        for (int k = 0; k < 4; k++) {
            double pq = nx * q[2 * k] + ny * q[2 * k + 1], pb = nx * bx[k] + ny * by[k];
            qmin = fmin(qmin, pq); qmax = fmax(qmax, pq);
            bmin = fmin(bmin, pb); bmax = fmax(bmax, pb);
        }
        if (qmax <= bmin || bmax <= qmin) return 0;
    }
    return 1;
}

static PyObject *overlap(PyObject *self, PyObject *args) {
    double x, y, h, x0, x1, y0, y1;
    PyObject *o_polys, *o_pbits, *o_circ, *o_cbits;
    if (!PyArg_ParseTuple(args, "dddddddOOOO", &x, &y, &h, &x0, &x1, &y0, &y1,
                          &o_polys, &o_pbits, &o_circ, &o_cbits))
        return NULL;
    Py_buffer b[4];
    PyObject *objs[4] = {o_polys, o_pbits, o_circ, o_cbits};
    const char *names[4] = {"polys", "poly_bits", "circles", "circle_bits"};
    int got = 0;
    for (; got < 4; got++)
        if (get(objs[got], &b[got], 0, 8, names[got]) < 0) goto fail;
    long long bits = 0;
    {
        const double *polys = b[0].buf, *circ = b[2].buf;
        const long long *pbits = b[1].buf, *cbits = b[3].buf;
        Py_ssize_t np_ = b[0].len / 64, nc = b[2].len / 24;
        double c = cos(h), s = sin(h);
        for (Py_ssize_t k = 0; k < np_; k++) {
            double q[8];
            for (int i = 0; i < 4; i++) {  /* world -> robot frame */
                double dx = polys[8 * k + 2 * i] - x, dy = polys[8 * k + 2 * i + 1] - y;
                q[2 * i] = dx * c + dy * s;
                q[2 * i + 1] = -dx * s + dy * c;
            }
            if (quad_overlaps(q, x0, x1, y0, y1)) bits |= pbits[k];
        }
        for (Py_ssize_t k = 0; k < nc; k++) {
            double dx = circ[3 * k] - x, dy = circ[3 * k + 1] - y;
            double px = dx * c + dy * s, py = -dx * s + dy * c;
            double cx = fmin(fmax(px, x0), x1), cy = fmin(fmax(py, y0), y1);
            double ex = px - cx, ey = py - cy, r = circ[3 * k + 2];
            if (ex * ex + ey * ey < r * r) bits |= cbits[k];
        }
    }
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    return PyLong_FromLongLong(bits);
fail:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    return NULL;
}

static PyMethodDef methods[] = {
    {"overlap", overlap, METH_VARARGS, "Category bits of the shapes a robot-frame box overlaps."},
    {"cast", cast, METH_VARARGS, "Cast rays against segments and circles (see file header)."},
    {"place", place, METH_VARARGS, "Robot-frame rays to world rays (see file header)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_raykernel", "World ray-casting kernel.", -1, methods};

PyMODINIT_FUNC PyInit__raykernel(void) { return PyModule_Create(&module); }
