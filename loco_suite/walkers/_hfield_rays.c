/* Ray distances to a MuJoCo height field for a fan of rays, equal to mj_rayHfield's.
 *
 * mj_rayHfield tests both triangles of every grid square in the rectangle that a ray's
 * segment inside the field's box spans, padded by one square on each side: ~40 triangle
 * tests per heightmap ray on loco_suite's patch (0.05 m samples). Only the squares the ray
 * passes over at a height within their corners' range can be hit, ~2-3 of them. This module
 * tests only those (a slab test with a 1 um margin), with MuJoCo's own arithmetic in its order
 * for everything that reaches the result (the field's top and base boxes, the ray's map into
 * the geom frame, the basis of the ray's normal plane, the triangle test, the side walls), so
 * the distances are the same bit for bit (tested against mujoco.mj_rayHfield). Build with
 * -ffp-contract=off: fused multiply-adds would change the last bits.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#define MIN_VAL 1e-15      /* mjMINVAL */
#define SLACK_M 1e-6       /* margin of the square culling, against round-off */

typedef struct {
  const float* data;       /* the field's samples in [0, 1], nrow x ncol, row-major */
  int nrow, ncol;
  double size[4], xpos[3], xmat[9];
  double base_pos[3], base_size[3], top_pos[3], top_size[3];
} Field;

static double dot3(const double a[3], const double b[3]) {
  return a[0]*b[0] + a[1]*b[1] + a[2]*b[2];
}

static void normalize3(double v[3]) {
  double norm = sqrt(v[0]*v[0] + v[1]*v[1] + v[2]*v[2]);
  if (norm < MIN_VAL) {
    v[0] = 1; v[1] = 0; v[2] = 0;
  } else {
    double inv = 1/norm;
    v[0] *= inv; v[1] *= inv; v[2] *= inv;
  }
}

static void cross3(double res[3], const double a[3], const double b[3]) {
  double r0 = a[1]*b[2] - a[2]*b[1];
  double r1 = a[2]*b[0] - a[0]*b[2];
  double r2 = a[0]*b[1] - a[1]*b[0];
  res[0] = r0; res[1] = r1; res[2] = r2;
}

/* Point and direction in the frame (pos, mat): mat' (pnt - pos) and mat' vec. */
static void to_frame(const double pos[3], const double mat[9], const double pnt[3],
                     const double vec[3], double lpnt[3], double lvec[3]) {
  double d0 = pnt[0]-pos[0], d1 = pnt[1]-pos[1], d2 = pnt[2]-pos[2];
  lpnt[0] = mat[0]*d0 + mat[3]*d1 + mat[6]*d2;
  lpnt[1] = mat[1]*d0 + mat[4]*d1 + mat[7]*d2;
  lpnt[2] = mat[2]*d0 + mat[5]*d1 + mat[8]*d2;
  lvec[0] = mat[0]*vec[0] + mat[3]*vec[1] + mat[6]*vec[2];
  lvec[1] = mat[1]*vec[0] + mat[4]*vec[1] + mat[7]*vec[2];
  lvec[2] = mat[2]*vec[0] + mat[5]*vec[1] + mat[8]*vec[2];
}

/* Whether the ray meets the sphere of squared radius r2 about pos (a root of
 * a x^2 + 2 b x + c = 0 at x >= 0), as MuJoCo's bounding-sphere test. */
static int meets_sphere(const double pos[3], double r2, const double pnt[3],
                        const double vec[3]) {
  double dif[3] = {pnt[0]-pos[0], pnt[1]-pos[1], pnt[2]-pos[2]};
  double a = vec[0]*vec[0] + vec[1]*vec[1] + vec[2]*vec[2];
  double b = vec[0]*dif[0] + vec[1]*dif[1] + vec[2]*dif[2];
  double c = dif[0]*dif[0] + dif[1]*dif[1] + dif[2]*dif[2] - r2;
  double det = b*b - a*c;
  if (det < 0 || a < MIN_VAL) return 0;
  det = sqrt(det);
  return (-b-det)/a >= 0 || (-b+det)/a >= 0;
}

/* Nearest hit (-1: none) of the ray with the box (pos, mat, half-sizes size); face_hits[6]
 * (if given) gets each face's hit distance, -1 where that face is missed. */
static double box_hit(const double pos[3], const double mat[9], const double size[3],
                      const double pnt[3], const double vec[3], double* face_hits) {
  static const int other[3][2] = {{1, 2}, {0, 2}, {0, 1}};
  if (face_hits) {
    for (int i = 0; i < 6; i++) face_hits[i] = -1;
  }
  if (!meets_sphere(pos, size[0]*size[0] + size[1]*size[1] + size[2]*size[2], pnt, vec)) {
    return -1;
  }
  double lpnt[3], lvec[3];
  to_frame(pos, mat, pnt, vec, lpnt, lvec);
  double x = -1;
  for (int i = 0; i < 3; i++) {
    if (fabs(lvec[i]) <= MIN_VAL) continue;
    for (int side = -1; side <= 1; side += 2) {
      double sol = (side*size[i] - lpnt[i]) / lvec[i];
      if (sol < 0) continue;
      int a = other[i][0], b = other[i][1];
      if (fabs(lpnt[a] + sol*lvec[a]) <= size[a] && fabs(lpnt[b] + sol*lvec[b]) <= size[b]) {
        if (x < 0 || sol < x) x = sol;
        if (face_hits) face_hits[2*i + (side+1)/2] = sol;
      }
    }
  }
  return x;
}

/* Distance along lvec from lpnt to the triangle v (-1: a miss), MuJoCo's test: the
 * vertices projected on the plane normal to the ray (basis b0, b1), the origin's barycentric
 * coordinates there, then the ray's intersection with the triangle's plane. */
static double triangle_hit(double v[3][3], const double lpnt[3], const double lvec[3],
                           const double b0[3], const double b1[3]) {
  double dif[3][3], planar[3][2];
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) dif[i][j] = v[i][j] - lpnt[j];
  }
  for (int i = 0; i < 3; i++) {
    planar[i][0] = dot3(b0, dif[i]);
    planar[i][1] = dot3(b1, dif[i]);
  }
  for (int k = 0; k < 2; k++) {
    if ((planar[0][k] > 0 && planar[1][k] > 0 && planar[2][k] > 0) ||
        (planar[0][k] < 0 && planar[1][k] < 0 && planar[2][k] < 0)) {
      return -1;
    }
  }
  double A[4] = {planar[0][0]-planar[2][0], planar[1][0]-planar[2][0],
                 planar[0][1]-planar[2][1], planar[1][1]-planar[2][1]};
  double rhs[2] = {-planar[2][0], -planar[2][1]};
  double det = A[0]*A[3] - A[1]*A[2];
  if (fabs(det) < MIN_VAL) return -1;
  double t0 = (A[3]*rhs[0] - A[1]*rhs[1]) / det;
  double t1 = (-A[2]*rhs[0] + A[0]*rhs[1]) / det;
  if (t0 < 0 || t1 < 0 || t0+t1 > 1) return -1;
  double e0[3], e1[3], e2[3], nrm[3];
  for (int j = 0; j < 3; j++) {
    e0[j] = v[0][j] - v[2][j];
    e1[j] = v[1][j] - v[2][j];
    e2[j] = lpnt[j] - v[2][j];
  }
  cross3(nrm, e0, e1);
  double denom = dot3(lvec, nrm);
  if (fabs(denom) < MIN_VAL) return -1;
  return -dot3(e2, nrm) / denom;
}

#define MIN2(a, b) ((a) < (b) ? (a) : (b))
#define MAX2(a, b) ((a) > (b) ? (a) : (b))

/* The ray parameters [lo, hi] where p + t v lies in [a, b] widened by SLACK_M (inv_v = 1/v,
 * or 0 for a ray parallel to the slab); 0 if none. Only culls, so it need not round as
 * MuJoCo does. */
static int slab(double p, double v, double inv_v, double a, double b, double* lo,
                double* hi) {
  a -= SLACK_M;
  b += SLACK_M;
  if (fabs(v) <= MIN_VAL) {
    if (p < a || p > b) return 0;
    *lo = -INFINITY;
    *hi = INFINITY;
    return 1;
  }
  double ta = (a - p) * inv_v, tb = (b - p) * inv_v;
  *lo = MIN2(ta, tb);
  *hi = MAX2(ta, tb);
  return 1;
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
  double b0[3] = {1, 1, 1}, b1[3];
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
      double lo, hi;
      if (!slab(lpnt[0], lvec[0], inv[0], x0, x1, &lo, &hi)) continue;
      lo = MAX2(lo, ry_lo);
      hi = MIN2(hi, ry_hi);
      if (lo > hi) continue;
      double h00 = data[r*ncol+c]*size[2], h01 = data[r*ncol+c+1]*size[2];
      double h10 = data[(r+1)*ncol+c]*size[2], h11 = data[(r+1)*ncol+c+1]*size[2];
      double h_lo = MIN2(MIN2(h00, h01), MIN2(h10, h11));
      double h_hi = MAX2(MAX2(h00, h01), MAX2(h10, h11));
      double z_lo, z_hi;
      if (!slab(lpnt[2], lvec[2], inv[2], h_lo, h_hi, &z_lo, &z_hi)) continue;
      lo = MAX2(lo, z_lo);
      hi = MIN2(hi, z_hi);
      if (lo > hi || hi < 0) continue;
      double va[3][3] = {{x0, y0, h00}, {x1, y0, h01}, {x1, y1, h11}};
      double sol = triangle_hit(va, lpnt, lvec, b0, b1);
      if (sol >= 0 && (x < 0 || sol < x)) x = sol;
      double vb[3][3] = {{x0, y0, h00}, {x1, y1, h11}, {x0, y1, h10}};
      sol = triangle_hit(vb, lpnt, lvec, b0, b1);
      if (sol >= 0 && (x < 0 || sol < x)) x = sol;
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

PyDoc_STRVAR(distances_doc,
"distances(samples, nrow, ncol, size, xpos, xmat, origin, dirs, out) -> None\n\n"
"Distances along each ray dirs[k] (float64, (R, 3)) from origin (3,) to the height field\n"
"geom at xpos (3,), xmat (9,) with hfield_size size (4,) and samples (float32, nrow x ncol,\n"
"the field's slice of the model's hfield_data), into out (float64, (R,)): the same numbers\n"
"as mujoco.mj_rayHfield, -1 for a miss.");

static PyObject* distances(PyObject* self, PyObject* args) {
  Py_buffer data, size, xpos, xmat, origin, dirs, out;
  int nrow, ncol;
  if (!PyArg_ParseTuple(args, "y*iiy*y*y*y*y*w*", &data, &nrow, &ncol, &size, &xpos, &xmat,
                        &origin, &dirs, &out)) {
    return NULL;
  }
  PyObject* result = NULL;
  Py_ssize_t nray = out.len / (Py_ssize_t)sizeof(double);
  if (nrow < 2 || ncol < 2) {
    PyErr_Format(PyExc_ValueError, "a height field needs 2 x 2 samples or more, got %d x %d",
                 nrow, ncol);
    goto done;
  }
  if (!(check_len(&data, (Py_ssize_t)nrow*ncol*(Py_ssize_t)sizeof(float), "samples") &&
        check_len(&size, 4*sizeof(double), "size") &&
        check_len(&xpos, 3*sizeof(double), "xpos") &&
        check_len(&xmat, 9*sizeof(double), "xmat") &&
        check_len(&origin, 3*sizeof(double), "origin") &&
        check_len(&out, nray*(Py_ssize_t)sizeof(double), "out") &&
        check_len(&dirs, 3*nray*(Py_ssize_t)sizeof(double), "dirs"))) {
    goto done;
  }
  Field f;
  f.data = (const float*)data.buf;
  f.nrow = nrow;
  f.ncol = ncol;
  memcpy(f.size, size.buf, sizeof(f.size));
  memcpy(f.xpos, xpos.buf, sizeof(f.xpos));
  memcpy(f.xmat, xmat.buf, sizeof(f.xmat));
  /* The base box below the field and the top box holding its surface, as MuJoCo builds them. */
  f.base_size[0] = f.size[0]; f.base_size[1] = f.size[1]; f.base_size[2] = f.size[3]*0.5;
  f.top_size[0] = f.size[0]; f.top_size[1] = f.size[1]; f.top_size[2] = f.size[2]*0.5;
  for (int j = 0; j < 3; j++) {
    f.base_pos[j] = f.xpos[j] - f.xmat[3*j+2]*f.size[3]*0.5;
    f.top_pos[j] = f.xpos[j] + f.xmat[3*j+2]*f.size[2]*0.5;
  }
  const double* pnt = (const double*)origin.buf;
  const double* vec = (const double*)dirs.buf;
  double* dist = (double*)out.buf;
  Py_BEGIN_ALLOW_THREADS
  for (Py_ssize_t k = 0; k < nray; k++) dist[k] = field_hit(&f, pnt, vec + 3*k);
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
  PyBuffer_Release(&out);
  return result;
}

static PyMethodDef methods[] = {
  {"distances", distances, METH_VARARGS, distances_doc},
  {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
  PyModuleDef_HEAD_INIT, "_hfield_rays",
  "Height-field ray distances for a fan of rays, equal to mj_rayHfield's.", -1, methods,
};

PyMODINIT_FUNC PyInit__hfield_rays(void) { return PyModule_Create(&module); }
