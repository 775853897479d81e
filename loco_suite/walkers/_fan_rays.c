/* The heightmap's fans of rays cast into planes, boxes and height fields, as mj_multiRay.
 *
 * `fans` turns every sub-env's fan of rays to its base's pose, `readings` turns the cast
 * lengths into the heightmap's readings, and
 * `primitives` casts every sub-env's fan of a batch into its planes and boxes in one call,
 * with the arithmetic of loco_suite.walkers.ray_casting (MuJoCo's, tested bit for bit), where
 * numpy spends ~20 us per sub-env on ~40 array operations. `hfield` casts one fan into one
 * height field. mj_rayHfield tests both triangles of every grid square in the rectangle that a ray's
 * segment inside the field's box spans, padded by one square on each side: ~40 triangle
 * tests per heightmap ray on loco_suite's patch (0.05 m samples). Only the squares the ray
 * passes over at a height within their corners' range can be hit, ~1.2 of them. This module
 * tests only those (a slab test with a 1 um margin), with MuJoCo's own arithmetic in its order
 * for everything that reaches the result (the field's top and base boxes, the ray's map into
 * the geom frame, the basis of the ray's normal plane, the triangle test, the side walls), so
 * the distances are the same bit for bit (tested against mujoco.mj_rayHfield). A ray that
 * descends from above the field and stays over it (~90 % of the heightmap's on the patch)
 * skips the boxes, the padded rectangle and the side walls, which cannot change its result
 * (`descending_hit`); the others take MuJoCo's whole path (`field_hit`). Build with
 * -ffp-contract=off: fused multiply-adds would change the last bits.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#include "ray_math.h"

#define KIND_PLANE 0  /* the `kinds` of `primitives` */
#define KIND_BOX 1

typedef struct {
  const float* data;       /* the field's samples in [0, 1], nrow x ncol, row-major */
  int nrow, ncol;
  double size[4], xpos[3], xmat[9];
  double base_pos[3], base_size[3], top_pos[3], top_size[3];
  double dx, dy, inv_dx, inv_dy;  /* the squares' sides (MuJoCo's arithmetic) and inverses */
} Field;

/* The basis (b0, b1) of the plane normal to lvec, as mj_rayHfield builds it. */
static inline void normal_basis(const double lvec[3], double b0[3], double b1[3]) {
  b0[0] = b0[1] = b0[2] = 1;
  if (fabs(lvec[0]) >= fabs(lvec[1]) && fabs(lvec[0]) >= fabs(lvec[2])) {
    b0[0] = 0;
  } else if (fabs(lvec[1]) >= fabs(lvec[2])) {
    b0[1] = 0;
  } else {
    b0[2] = 0;
  }
  double scl = -dot3(lvec, b0) / dot3(lvec, lvec);
  for (int j = 0; j < 3; j++) b1[j] = b0[j] + scl*lvec[j];
  normalize3(b1);
  cross3(b0, b1, lvec);
  normalize3(b0);
}

/* The nearer of x (-1: none) and the ray's hits on the square [x0, x1] x [y0, y1]'s two
 * triangles (corner heights h00 at (x0, y0), h01 at (x1, y0), h10 at (x0, y1), h11), in
 * mj_rayHfield's order. */
static inline double square_hit(double x0, double x1, double y0, double y1, double h00,
                                double h01, double h10, double h11, const double lpnt[3],
                                const double lvec[3], const double b0[3], const double b1[3],
                                double x) {
  double va[3][3] = {{x0, y0, h00}, {x1, y0, h01}, {x1, y1, h11}};
  double sol = triangle_hit(va, lpnt, lvec, b0, b1);
  if (sol >= 0 && (x < 0 || sol < x)) x = sol;
  double vb[3][3] = {{x0, y0, h00}, {x1, y1, h11}, {x0, y1, h10}};
  sol = triangle_hit(vb, lpnt, lvec, b0, b1);
  if (sol >= 0 && (x < 0 || sol < x)) x = sol;
  return x;
}

#define UNDECIDED (-2.0)  /* descending_hit: leave the ray to field_hit */

/* Narrows the ray parameters [*lo, *hi] to where p + t v lies in [a, b] (slab's margin);
 * 0 if none is left. Only culls. */
static inline int narrow(double p, double v, double inv_v, double a, double b, double* lo,
                         double* hi) {
  double ta, tb;
  if (!slab(p, v, inv_v, a, b, &ta, &tb)) return 0;
  *lo = MAX2(*lo, ta);
  *hi = MIN2(*hi, tb);
  return *lo <= *hi;
}

/* The heightmap's common ray, decided without MuJoCo's boxes and its padded rectangle: one
 * that descends from above the field's top box and stays inside the field's extent (with a
 * margin) while its height is within the box's. MuJoCo's top box is then entered through its
 * top face and left through its bottom one, no side wall is crossed, and the base box (below
 * the zero level) lies beyond every triangle hit above SLACK_M; mj_rayHfield's answer is the
 * nearest triangle hit over the squares this segment spans. Those are all tested (a slab test
 * with a margin, then MuJoCo's triangle test); for a ray over one square that square alone.
 * A ray that passes beside the field down to the base box's bottom misses (-1). UNDECIDED
 * where none of these holds or the hit is within SLACK_M of the zero level. */
static double descending_hit(const Field* f, const double lpnt[3], const double lvec[3]) {
  const double* size = f->size;
  if (!(lvec[2] < -MIN_VAL) || !(lpnt[2] > size[2] + SLACK_M)) return UNDECIDED;
  double inv_z = 1/lvec[2];
  double t_in = (size[2] + SLACK_M - lpnt[2]) * inv_z, t_out = (-SLACK_M - lpnt[2]) * inv_z;
  double xa = lpnt[0] + t_in*lvec[0], xb = lpnt[0] + t_out*lvec[0];
  double ya = lpnt[1] + t_in*lvec[1], yb = lpnt[1] + t_out*lvec[1];
  double x_lo = MIN2(xa, xb) - SLACK_M, x_hi = MAX2(xa, xb) + SLACK_M;
  double y_lo = MIN2(ya, yb) - SLACK_M, y_hi = MAX2(ya, yb) + SLACK_M;
  if (!(x_lo > -size[0] && x_hi < size[0] && y_lo > -size[1] && y_hi < size[1])) {
    /* Beside the field down to the base box's bottom: both of MuJoCo's boxes are missed. */
    double t_base = (-size[3] - SLACK_M - lpnt[2]) * inv_z;
    double xc = lpnt[0] + t_base*lvec[0], yc = lpnt[1] + t_base*lvec[1];
    if (MAX2(xa, xc) < -size[0] - SLACK_M || MIN2(xa, xc) > size[0] + SLACK_M ||
        MAX2(ya, yc) < -size[1] - SLACK_M || MIN2(ya, yc) > size[1] + SLACK_M) {
      return -1;
    }
    return UNDECIDED;
  }
  const int ncol = f->ncol;
  int c_lo = (int)((x_lo + size[0]) * f->inv_dx), c_hi = (int)((x_hi + size[0]) * f->inv_dx);
  int r_lo = (int)((y_lo + size[1]) * f->inv_dy), r_hi = (int)((y_hi + size[1]) * f->inv_dy);
  if (c_hi > ncol-2) c_hi = ncol-2;
  if (r_hi > f->nrow-2) r_hi = f->nrow-2;
  double b0[3], b1[3];
  normal_basis(lvec, b0, b1);
  const float* data = f->data;
  const double dx = f->dx, dy = f->dy, hz = size[2];
  double x = -1;
  if (c_lo == c_hi && r_lo == r_hi) {
    int k = r_lo*ncol + c_lo;
    x = square_hit(dx*c_lo - size[0], dx*(c_lo+1) - size[0], dy*r_lo - size[1],
                   dy*(r_lo+1) - size[1], data[k]*hz, data[k+1]*hz, data[k+ncol]*hz,
                   data[k+ncol+1]*hz, lpnt, lvec, b0, b1, x);
  } else {
    double inv[3];
    for (int j = 0; j < 3; j++) inv[j] = fabs(lvec[j]) <= MIN_VAL ? 0 : 1/lvec[j];
    for (int r = r_lo; r <= r_hi; r++) {
      double y0 = dy*r - size[1], y1 = dy*(r+1) - size[1];
      double row_lo = t_in, row_hi = t_out;
      if (r_lo < r_hi && !narrow(lpnt[1], lvec[1], inv[1], y0, y1, &row_lo, &row_hi)) continue;
      for (int c = c_lo; c <= c_hi; c++) {
        double x0 = dx*c - size[0], x1 = dx*(c+1) - size[0];
        double lo = row_lo, hi = row_hi;
        if (c_lo < c_hi && !narrow(lpnt[0], lvec[0], inv[0], x0, x1, &lo, &hi)) continue;
        int k = r*ncol + c;
        double h00 = data[k]*hz, h01 = data[k+1]*hz;
        double h10 = data[k+ncol]*hz, h11 = data[k+ncol+1]*hz;
        if (!narrow(lpnt[2], lvec[2], inv[2], MIN2(MIN2(h00, h01), MIN2(h10, h11)),
                    MAX2(MAX2(h00, h01), MAX2(h10, h11)), &lo, &hi)) {
          continue;
        }
        x = square_hit(x0, x1, y0, y1, h00, h01, h10, h11, lpnt, lvec, b0, b1, x);
      }
    }
  }
  if (x < 0 || lpnt[2] + x*lvec[2] < SLACK_M) return UNDECIDED;
  return x;
}

/* One ray: mj_rayHfield's distance (-1: a miss). */
static double field_hit(const Field* f, const double pnt[3], const double vec[3]) {
  const double* size = f->size;
  const int nrow = f->nrow, ncol = f->ncol;
  double faces[6];
  double top = box_hit(f->top_pos, f->xmat, f->top_size, pnt, vec, faces);
  if (top < 0) return box_hit(f->base_pos, f->xmat, f->base_size, pnt, vec, NULL);

  double lpnt[3], lvec[3];
  to_frame(f->xpos, f->xmat, pnt, vec, lpnt, lvec);
  double b0[3], b1[3];
  normal_basis(lvec, b0, b1);

  /* The segment inside the top box, and MuJoCo's padded rectangle of squares. */
  double seg[2] = {0, top};
  for (int i = 0; i < 6; i++) {
    if (faces[i] > seg[1]) {
      seg[0] = top;
      seg[1] = faces[i];
    }
  }
  double dx = (2.0*size[0]) / (ncol-1), dy = (2.0*size[1]) / (nrow-1);
  double sx[2], sy[2];
  for (int i = 0; i < 2; i++) {
    sx[i] = (lpnt[0] + seg[i]*lvec[0] + size[0]) / dx;
    sy[i] = (lpnt[1] + seg[i]*lvec[1] + size[1]) / dy;
  }
  int cmin = (int)floor(fmin(sx[0], sx[1])) - 1, cmax = (int)ceil(fmax(sx[0], sx[1])) + 1;
  int rmin = (int)floor(fmin(sy[0], sy[1])) - 1, rmax = (int)ceil(fmax(sy[0], sy[1])) + 1;
  if (cmin < 0) cmin = 0;
  if (rmin < 0) rmin = 0;
  if (cmax > ncol-1) cmax = ncol-1;
  if (rmax > nrow-1) rmax = nrow-1;

  /* Within it, only squares whose box (xy, and z between the corners' heights) the ray
   * passes through can hold a hit; both their triangles get MuJoCo's test. */
  const float* data = f->data;
  double inv[3], inv_dx = 1/dx;
  for (int j = 0; j < 3; j++) inv[j] = fabs(lvec[j]) <= MIN_VAL ? 0 : 1/lvec[j];
  double x = -1;
  for (int r = rmin; r < rmax; r++) {
    double y0 = dy*r - size[1], y1 = dy*(r+1) - size[1];
    double ry_lo, ry_hi;
    if (!slab(lpnt[1], lvec[1], inv[1], y0, y1, &ry_lo, &ry_hi)) continue;
    /* The columns the ray's x spans while its y is in this row. */
    int c_lo = cmin, c_hi = cmax;
    if (isfinite(ry_lo)) {
      double xa = lpnt[0] + ry_lo*lvec[0], xb = lpnt[0] + ry_hi*lvec[0];
      double first = floor((MIN2(xa, xb) - SLACK_M + size[0]) * inv_dx - SLACK_M);
      double last = floor((MAX2(xa, xb) + SLACK_M + size[0]) * inv_dx + SLACK_M) + 1;
      if (first > c_lo) c_lo = (int)first;
      if (last < c_hi) c_hi = (int)last;
    }
    for (int c = c_lo; c < c_hi; c++) {
      double x0 = dx*c - size[0], x1 = dx*(c+1) - size[0];
      double lo = ry_lo, hi = ry_hi;
      if (!narrow(lpnt[0], lvec[0], inv[0], x0, x1, &lo, &hi)) continue;
      double h00 = data[r*ncol+c]*size[2], h01 = data[r*ncol+c+1]*size[2];
      double h10 = data[(r+1)*ncol+c]*size[2], h11 = data[(r+1)*ncol+c+1]*size[2];
      double h_lo = MIN2(MIN2(h00, h01), MIN2(h10, h11));
      double h_hi = MAX2(MAX2(h00, h01), MAX2(h10, h11));
      if (!narrow(lpnt[2], lvec[2], inv[2], h_lo, h_hi, &lo, &hi) || hi < 0) continue;
      x = square_hit(x0, x1, y0, y1, h00, h01, h10, h11, lpnt, lvec, b0, b1, x);
    }
  }

  /* The base box below the field (MuJoCo's first candidate) is nearer only if the ray
   * reaches its top, the field's zero level, before any triangle hit. */
  if (x < 0 || lvec[2] >= 0 || lpnt[2] + x*lvec[2] < SLACK_M) {
    double base = box_hit(f->base_pos, f->xmat, f->base_size, pnt, vec, NULL);
    if (base >= 0 && (x < 0 || base < x)) x = base;
  }

  /* Side walls of the top box: a hit below the field's edge profile counts. */
  for (int i = 0; i < 4; i++) {
    if (faces[i] < 0 || !(faces[i] < x || x < 0)) continue;
    double z = (lpnt[2] + faces[i]*lvec[2]) / size[2];
    double y, y0;
    int k0, k1;
    if (i < 2) {
      y = (lpnt[1] + faces[i]*lvec[1] + size[1]) / dy;
      y0 = fmax(0, fmin(nrow-2, floor(y)));
      k0 = (int)y0*ncol + (i == 1 ? ncol-1 : 0);
      k1 = ((int)y0 + 1)*ncol + (i == 1 ? ncol-1 : 0);
    } else {
      y = (lpnt[0] + faces[i]*lvec[0] + size[0]) / dx;
      y0 = fmax(0, fmin(ncol-2, floor(y)));
      k0 = (int)y0 + (i == 3 ? (nrow-1)*ncol : 0);
      k1 = (int)y0 + 1 + (i == 3 ? (nrow-1)*ncol : 0);
    }
    double z0 = data[k0], z1 = data[k1];
    if (z < z0*(y0+1-y) + z1*(y-y0)) x = faces[i];
  }
  return x;
}

static int check_len(const Py_buffer* buf, Py_ssize_t n, const char* name) {
  if (buf->len != n) {
    PyErr_Format(PyExc_ValueError, "%s: expected %zd bytes, got %zd", name, n, buf->len);
    return 0;
  }
  return 1;
}

PyDoc_STRVAR(hfield_doc,
"hfield(samples, nrow, ncol, size, xpos, xmat, geom, origin, dirs, geom_id, dist) -> None\n\n"
"Casts the rays dirs[k] (float64, (R, 3)) from origin (3,) into the height field geom `geom`\n"
"at xpos (3,), xmat (9,) with hfield_size size (4,) and samples (float32, nrow x ncol, its\n"
"slice of the model's hfield_data), with the distances of mujoco.mj_rayHfield, and keeps\n"
"in geom_id (int32, (R,)) and dist (float64, (R,)) the nearer hit of each ray (the lower\n"
"geom id at equal distances; -1 and -1 for none yet).");

/* The field's derived boxes and square sides, as MuJoCo builds them. */
static void field_setup(Field* f, const float* data, int nrow, int ncol, const double size[4],
                        const double xpos[3], const double xmat[9]) {
  f->data = data;
  f->nrow = nrow;
  f->ncol = ncol;
  memcpy(f->size, size, sizeof(f->size));
  memcpy(f->xpos, xpos, sizeof(f->xpos));
  memcpy(f->xmat, xmat, sizeof(f->xmat));
  /* The base box below the field and the top box holding its surface. */
  f->base_size[0] = f->size[0]; f->base_size[1] = f->size[1]; f->base_size[2] = f->size[3]*0.5;
  f->top_size[0] = f->size[0]; f->top_size[1] = f->size[1]; f->top_size[2] = f->size[2]*0.5;
  for (int j = 0; j < 3; j++) {
    f->base_pos[j] = f->xpos[j] - f->xmat[3*j+2]*f->size[3]*0.5;
    f->top_pos[j] = f->xpos[j] + f->xmat[3*j+2]*f->size[2]*0.5;
  }
  f->dx = (2.0*f->size[0]) / (ncol-1);
  f->dy = (2.0*f->size[1]) / (nrow-1);
  f->inv_dx = 1/f->dx;
  f->inv_dy = 1/f->dy;
}

/* Casts nray rays vec (nray x 3) from pnt into the field, keeping each ray's nearer hit. */
static void cast_fan(const Field* f, int geom, const double pnt[3], const double* vec,
                     Py_ssize_t nray, int* geom_id, double* dist) {
  for (Py_ssize_t k = 0; k < nray; k++) {
    double lpnt[3], lvec[3];
    to_frame(f->xpos, f->xmat, pnt, vec + 3*k, lpnt, lvec);
    double hit = descending_hit(f, lpnt, lvec);
    if (hit == UNDECIDED) hit = field_hit(f, pnt, vec + 3*k);
    keep_nearest(hit, geom, dist + k, geom_id + k);
  }
}

static int check_grid(int nrow, int ncol) {
  if (nrow < 2 || ncol < 2) {
    PyErr_Format(PyExc_ValueError, "a height field needs 2 x 2 samples or more, got %d x %d",
                 nrow, ncol);
    return 0;
  }
  return 1;
}

static PyObject* hfield(PyObject* self, PyObject* args) {
  Py_buffer data, size, xpos, xmat, origin, dirs, ids, out;
  int nrow, ncol, geom;
  if (!PyArg_ParseTuple(args, "y*iiy*y*y*iy*y*w*w*", &data, &nrow, &ncol, &size, &xpos, &xmat,
                        &geom, &origin, &dirs, &ids, &out)) {
    return NULL;
  }
  PyObject* result = NULL;
  Py_ssize_t nray = out.len / (Py_ssize_t)sizeof(double);
  if (!(check_grid(nrow, ncol) &&
        check_len(&data, (Py_ssize_t)nrow*ncol*(Py_ssize_t)sizeof(float), "samples") &&
        check_len(&size, 4*sizeof(double), "size") &&
        check_len(&xpos, 3*sizeof(double), "xpos") &&
        check_len(&xmat, 9*sizeof(double), "xmat") &&
        check_len(&origin, 3*sizeof(double), "origin") &&
        check_len(&out, nray*(Py_ssize_t)sizeof(double), "dist") &&
        check_len(&ids, nray*(Py_ssize_t)sizeof(int), "geom_id") &&
        check_len(&dirs, 3*nray*(Py_ssize_t)sizeof(double), "dirs"))) {
    goto done;
  }
  Field f;
  field_setup(&f, (const float*)data.buf, nrow, ncol, (const double*)size.buf,
              (const double*)xpos.buf, (const double*)xmat.buf);
  Py_BEGIN_ALLOW_THREADS
  cast_fan(&f, geom, (const double*)origin.buf, (const double*)dirs.buf, nray, (int*)ids.buf,
           (double*)out.buf);
  Py_END_ALLOW_THREADS
  result = Py_None;
  Py_INCREF(result);
done:
  PyBuffer_Release(&data);
  PyBuffer_Release(&size);
  PyBuffer_Release(&xpos);
  PyBuffer_Release(&xmat);
  PyBuffer_Release(&origin);
  PyBuffer_Release(&dirs);
  PyBuffer_Release(&ids);
  PyBuffer_Release(&out);
  return result;
}

PyDoc_STRVAR(hfields_doc,
"hfields(samples, grids, poses, fans, origins, dirs, geom_id, dist[, yaw_cos_sin, slopes,\n"
"bounds]) -> None\n\n"
"`hfield` for m (fan, height field) pairs of a batch in one call: pair p casts the fan\n"
"fans[p] (int32, (m,); -1 skips the pair), its rays dirs[fans[p]] (float64, (n, R, 3)) from\n"
"origins[fans[p]] (n, 3), into the field with samples[p] (a sequence of m float32 buffers),\n"
"grids[p] = (nrow, ncol, geom) (int32, (m, 3)) and poses[p] = hfield_size, xpos, xmat\n"
"(float64, (m, 16)), keeping each ray's nearer hit in geom_id (int32, (n, R)) and dist\n"
"(float64, (n, R)). With yaw_cos_sin (n, 2), slopes (4,) and bounds (m, 6) = the field's\n"
"world bounding box (low, high), a pair is cast only when the fan can reach its box (as\n"
"`primitives` culls boxes).");

static PyObject* hfields(PyObject* self, PyObject* args) {
  PyObject* samples;
  Py_buffer grids, poses, fans, origins, dirs, ids, out;
  Py_buffer yaw = {0}, slopes = {0}, bounds = {0};  /* the optional culling */
  if (!PyArg_ParseTuple(args, "Oy*y*y*y*y*w*w*|y*y*y*", &samples, &grids, &poses, &fans,
                        &origins, &dirs, &ids, &out, &yaw, &slopes, &bounds)) {
    return NULL;
  }
  int culled = bounds.obj != NULL;
  PyObject* result = NULL;
  PyObject* seq = PySequence_Fast(samples, "samples must be a sequence of buffers");
  Py_buffer* views = NULL;
  Py_ssize_t m = fans.len / (Py_ssize_t)sizeof(int), got = 0;
  Py_ssize_t n = origins.len / (3*(Py_ssize_t)sizeof(double));
  Py_ssize_t nray = n ? out.len / (n*(Py_ssize_t)sizeof(double)) : 0;
  if (!seq) goto done;
  if (PySequence_Fast_GET_SIZE(seq) != m) {
    PyErr_Format(PyExc_ValueError, "samples: expected %zd buffers, got %zd", m,
                 PySequence_Fast_GET_SIZE(seq));
    goto done;
  }
  if (!(check_len(&grids, 3*m*(Py_ssize_t)sizeof(int), "grids") &&
        check_len(&poses, 16*m*(Py_ssize_t)sizeof(double), "poses") &&
        check_len(&origins, 3*n*(Py_ssize_t)sizeof(double), "origins") &&
        check_len(&out, n*nray*(Py_ssize_t)sizeof(double), "dist") &&
        check_len(&ids, n*nray*(Py_ssize_t)sizeof(int), "geom_id") &&
        check_len(&dirs, 3*n*nray*(Py_ssize_t)sizeof(double), "dirs"))) {
    goto done;
  }
  if (culled && !(check_len(&yaw, 2*n*(Py_ssize_t)sizeof(double), "yaw_cos_sin") &&
                  check_len(&slopes, 4*sizeof(double), "slopes") &&
                  check_len(&bounds, 6*m*(Py_ssize_t)sizeof(double), "bounds"))) {
    goto done;
  }
  const int* grid = (const int*)grids.buf;
  const int* fan = (const int*)fans.buf;
  views = PyMem_Calloc(m ? m : 1, sizeof(Py_buffer));
  if (!views) {
    PyErr_NoMemory();
    goto done;
  }
  for (; got < m; got++) {
    if (PyObject_GetBuffer(PySequence_Fast_GET_ITEM(seq, got), views + got, PyBUF_SIMPLE)) {
      goto done;
    }
    int nrow = grid[3*got], ncol = grid[3*got+1];
    if (!check_grid(nrow, ncol) ||
        !check_len(views + got, (Py_ssize_t)nrow*ncol*(Py_ssize_t)sizeof(float), "samples")) {
      got++;
      goto done;
    }
    if (fan[got] < -1 || fan[got] >= n) {
      PyErr_Format(PyExc_ValueError, "fans[%zd] = %d is not one of the %zd fans (or -1)", got,
                   fan[got], n);
      got++;
      goto done;
    }
  }
  const double* pose = (const double*)poses.buf;
  Py_BEGIN_ALLOW_THREADS
  for (Py_ssize_t p = 0; p < m; p++) {
    Py_ssize_t i = fan[p];
    if (i < 0) continue;
    const double* pnt = (const double*)origins.buf + 3*i;
    if (culled) {
      const double* cos_sin = (const double*)yaw.buf + 2*i;
      const double* box = (const double*)bounds.buf + 6*p;
      if (!fan_reaches(pnt, cos_sin[0], cos_sin[1], (const double*)slopes.buf, box, box + 3)) {
        continue;
      }
    }
    Field f;
    const double* q = pose + 16*p;
    field_setup(&f, (const float*)views[p].buf, grid[3*p], grid[3*p+1], q, q + 4, q + 7);
    cast_fan(&f, grid[3*p+2], pnt, (const double*)dirs.buf + 3*nray*i, nray,
             (int*)ids.buf + nray*i, (double*)out.buf + nray*i);
  }
  Py_END_ALLOW_THREADS
  result = Py_None;
  Py_INCREF(result);
done:
  for (Py_ssize_t p = 0; p < got; p++) PyBuffer_Release(views + p);
  PyMem_Free(views);
  Py_XDECREF(seq);
  PyBuffer_Release(&grids);
  PyBuffer_Release(&poses);
  PyBuffer_Release(&fans);
  PyBuffer_Release(&origins);
  PyBuffer_Release(&dirs);
  PyBuffer_Release(&ids);
  PyBuffer_Release(&out);
  PyBuffer_Release(&yaw);
  PyBuffer_Release(&slopes);
  PyBuffer_Release(&bounds);
  return result;
}

PyDoc_STRVAR(primitives_doc,
"primitives(origins, dirs, yaw_cos_sin, slopes, ids, kinds, pos, mat, size, low, high,"
" geom_id, dist) -> None\n\n"
"For each sub-env i, casts its fan of rays dirs[i] (float64, (n, R, 3)) from origins[i]\n"
"(n, 3), turned by the yaw of yaw_cos_sin[i] (n, 2), into its geoms: ids (int32, (n, G)),\n"
"kinds (int32, (n, G): 0 a plane, 1 a box, other values skipped), pos (n, G, 3), mat\n"
"(n, G, 9), size (n, G, 3). A box is skipped when its world bounding box [low, high]\n"
"(n, G, 3) lies out of the fan's reach (its rays' xy travel per metre of descent fills the\n"
"yaw frame's rectangle slopes = (x_lo, x_hi, y_lo, y_hi)), and tested only by rays that can\n"
"enter it. Writes each ray's nearest hit into geom_id (int32, (n, R)) and dist (float64,\n"
"(n, R)): the lowest geom id at equal distances, -1 and -1 for a miss.");

static PyObject* primitives(PyObject* self, PyObject* args) {
  Py_buffer origins, dirs, yaw, slopes, ids, kinds, pos, mat, size, low, high, out_id, out_dist;
  if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*y*w*w*", &origins, &dirs, &yaw, &slopes,
                        &ids, &kinds, &pos, &mat, &size, &low, &high, &out_id, &out_dist)) {
    return NULL;
  }
  int* in_reach = NULL;
  PyObject* result = NULL;
  Py_ssize_t n = origins.len / (3*(Py_ssize_t)sizeof(double));
  Py_ssize_t nray = n ? out_dist.len / (n*(Py_ssize_t)sizeof(double)) : 0;
  Py_ssize_t ngeom = n ? ids.len / (n*(Py_ssize_t)sizeof(int)) : 0;
  if (!(check_len(&origins, 3*n*(Py_ssize_t)sizeof(double), "origins") &&
        check_len(&dirs, 3*n*nray*(Py_ssize_t)sizeof(double), "dirs") &&
        check_len(&yaw, 2*n*(Py_ssize_t)sizeof(double), "yaw_cos_sin") &&
        check_len(&slopes, 4*sizeof(double), "slopes") &&
        check_len(&out_dist, n*nray*(Py_ssize_t)sizeof(double), "dist") &&
        check_len(&out_id, n*nray*(Py_ssize_t)sizeof(int), "geom_id") &&
        check_len(&ids, n*ngeom*(Py_ssize_t)sizeof(int), "ids") &&
        check_len(&kinds, n*ngeom*(Py_ssize_t)sizeof(int), "kinds") &&
        check_len(&pos, 3*n*ngeom*(Py_ssize_t)sizeof(double), "pos") &&
        check_len(&mat, 9*n*ngeom*(Py_ssize_t)sizeof(double), "mat") &&
        check_len(&size, 3*n*ngeom*(Py_ssize_t)sizeof(double), "size") &&
        check_len(&low, 3*n*ngeom*(Py_ssize_t)sizeof(double), "low") &&
        check_len(&high, 3*n*ngeom*(Py_ssize_t)sizeof(double), "high"))) {
    goto done;
  }
  const int* id = (const int*)ids.buf;
  const int* kind = (const int*)kinds.buf;
  const double *p = (const double*)pos.buf, *m = (const double*)mat.buf;
  const double *sz = (const double*)size.buf, *lo = (const double*)low.buf;
  const double* hi = (const double*)high.buf;
  const double* cos_sin = (const double*)yaw.buf;
  in_reach = PyMem_Malloc((ngeom ? ngeom : 1) * sizeof(int));
  if (!in_reach) {
    PyErr_NoMemory();
    goto done;
  }
  Py_BEGIN_ALLOW_THREADS
  for (Py_ssize_t i = 0; i < n; i++) {
    const double* pnt = (const double*)origins.buf + 3*i;
    for (Py_ssize_t g = 0; g < ngeom; g++) {
      Py_ssize_t a = i*ngeom + g;
      in_reach[g] = kind[a] == KIND_PLANE ||
          (kind[a] == KIND_BOX && fan_reaches(pnt, cos_sin[2*i], cos_sin[2*i+1],
                                              (const double*)slopes.buf, lo + 3*a, hi + 3*a));
    }
    for (Py_ssize_t k = 0; k < nray; k++) {
      const double* vec = (const double*)dirs.buf + 3*(i*nray + k);
      double inv[3];
      for (int j = 0; j < 3; j++) inv[j] = fabs(vec[j]) <= MIN_VAL ? 0 : 1/vec[j];
      double best = -1;
      int best_id = -1;
      for (Py_ssize_t g = i*ngeom; g < (i+1)*ngeom; g++) {
        if (!in_reach[g - i*ngeom]) continue;
        double hit;
        if (kind[g] == KIND_PLANE) {
          hit = plane_hit(p + 3*g, m + 9*g, sz + 3*g, pnt, vec);
        } else {
          if (!may_enter(lo + 3*g, hi + 3*g, pnt, vec, inv)) continue;
          hit = box_ahead_hit(p + 3*g, m + 9*g, sz + 3*g, pnt, vec);
        }
        keep_nearest(hit, id[g], &best, &best_id);
      }
      ((double*)out_dist.buf)[i*nray + k] = best;
      ((int*)out_id.buf)[i*nray + k] = best_id;
    }
  }
  Py_END_ALLOW_THREADS
  result = Py_None;
  Py_INCREF(result);
done:
  PyMem_Free(in_reach);
  PyBuffer_Release(&origins);
  PyBuffer_Release(&dirs);
  PyBuffer_Release(&yaw);
  PyBuffer_Release(&slopes);
  PyBuffer_Release(&ids);
  PyBuffer_Release(&kinds);
  PyBuffer_Release(&pos);
  PyBuffer_Release(&mat);
  PyBuffer_Release(&size);
  PyBuffer_Release(&low);
  PyBuffer_Release(&high);
  PyBuffer_Release(&out_id);
  PyBuffer_Release(&out_dist);
  return result;
}

PyDoc_STRVAR(fans_doc,
"fans(base_pos, yaw_rad, head_offset_m, local_xy, dirs_z, origins, yaw_cos_sin, dirs) -> None\n\n"
"The fans of n bases at base_pos (float64, (n, 3)) facing yaw_rad (n,): each fan's origin,\n"
"head_offset_m ahead of its base along the yaw, into origins (n, 3); (cos, sin) of each yaw\n"
"(libm's) into yaw_cos_sin (n, 2); the R rays' directions into dirs (n, R, 3): the body-frame\n"
"local_xy (R, 2) turned by the yaw (OpenBLAS's dgemm arithmetic: the second product fused\n"
"onto the first), dirs_z (R,) unchanged.");

static PyObject* fans(PyObject* self, PyObject* args) {
  Py_buffer base, yaws, local, dz, origins, yaw_cs, dirs;
  double head_offset;
  if (!PyArg_ParseTuple(args, "y*y*dy*y*w*w*w*", &base, &yaws, &head_offset, &local, &dz,
                        &origins, &yaw_cs, &dirs)) {
    return NULL;
  }
  PyObject* result = NULL;
  const Py_ssize_t n = yaws.len / (Py_ssize_t)sizeof(double);
  const Py_ssize_t nray = dz.len / (Py_ssize_t)sizeof(double);
  if (check_len(&base, 3*n*(Py_ssize_t)sizeof(double), "base_pos") &&
      check_len(&local, 2*nray*(Py_ssize_t)sizeof(double), "local_xy") &&
      check_len(&origins, 3*n*(Py_ssize_t)sizeof(double), "origins") &&
      check_len(&yaw_cs, 2*n*(Py_ssize_t)sizeof(double), "yaw_cos_sin") &&
      check_len(&dirs, 3*n*nray*(Py_ssize_t)sizeof(double), "dirs")) {
    const double *b = base.buf, *yaw = yaws.buf, *xy = local.buf, *z = dz.buf;
    double *o = origins.buf, *cs = yaw_cs.buf, *d = dirs.buf;
    for (Py_ssize_t i = 0; i < n; i++) {
      const double c = cos(yaw[i]), s = sin(yaw[i]);
      cs[2*i] = c;
      cs[2*i+1] = s;
      o[3*i] = b[3*i] + c * head_offset;
      o[3*i+1] = b[3*i+1] + s * head_offset;
      o[3*i+2] = b[3*i+2];
      double* ray = d + 3*i*nray;
      for (Py_ssize_t k = 0; k < nray; k++, ray += 3) {
        const double lx = xy[2*k], ly = xy[2*k+1];
        ray[0] = fma(ly, -s, lx * c);
        ray[1] = fma(ly, c, lx * s);
        ray[2] = z[k];
      }
    }
    result = Py_None;
    Py_INCREF(result);
  }
  PyBuffer_Release(&base);
  PyBuffer_Release(&yaws);
  PyBuffer_Release(&local);
  PyBuffer_Release(&dz);
  PyBuffer_Release(&origins);
  PyBuffer_Release(&yaw_cs);
  PyBuffer_Release(&dirs);
  return result;
}

PyDoc_STRVAR(readings_doc,
"readings(dist, geom_id, down, min_range_m, max_range_m, out) -> None\n\n"
"The heightmap's readings (m) into out (float64, (n, R)) from the rays' cast lengths dist\n"
"(n, R) and hit geoms geom_id (int32, (n, R); < 0 a miss, which reads max_range_m): each ray's\n"
"length times its vertical fraction down (R,), clipped to [min_range_m, max_range_m] (numpy's\n"
"clip: NaN passes).");

static PyObject* readings(PyObject* self, PyObject* args) {
  Py_buffer dist, ids, down, out;
  double min_m, max_m;
  if (!PyArg_ParseTuple(args, "y*y*y*ddw*", &dist, &ids, &down, &min_m, &max_m, &out)) {
    return NULL;
  }
  PyObject* result = NULL;
  const Py_ssize_t nray = down.len / (Py_ssize_t)sizeof(double);
  const Py_ssize_t size = dist.len / (Py_ssize_t)sizeof(double);
  if (nray > 0 && size % nray == 0 &&
      check_len(&ids, size*(Py_ssize_t)sizeof(int), "geom_id") &&
      check_len(&out, size*(Py_ssize_t)sizeof(double), "out")) {
    const double *d = dist.buf, *v = down.buf;
    const int* id = ids.buf;
    double* o = out.buf;
    for (Py_ssize_t e = 0; e < size; e++) {
      double h = id[e] < 0 ? max_m : d[e] * v[e % nray];
      if (h == h) h = h < min_m ? min_m : (h > max_m ? max_m : h);
      o[e] = h;
    }
    result = Py_None;
    Py_INCREF(result);
  } else if (!PyErr_Occurred()) {
    PyErr_SetString(PyExc_ValueError, "dist must hold whole rows of the R rays of down");
  }
  PyBuffer_Release(&dist);
  PyBuffer_Release(&ids);
  PyBuffer_Release(&down);
  PyBuffer_Release(&out);
  return result;
}

static PyMethodDef methods[] = {
  {"fans", fans, METH_VARARGS, fans_doc},
  {"readings", readings, METH_VARARGS, readings_doc},
  {"hfield", hfield, METH_VARARGS, hfield_doc},
  {"hfields", hfields, METH_VARARGS, hfields_doc},
  {"primitives", primitives, METH_VARARGS, primitives_doc},
  {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
  PyModuleDef_HEAD_INIT, "_fan_rays",
  "Fans of heightmap rays cast into planes, boxes and height fields, as mj_multiRay.", -1,
  methods,
};

PyMODINIT_FUNC PyInit__fan_rays(void) { return PyModule_Create(&module); }
