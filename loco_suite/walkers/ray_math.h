/* Ray-geometry arithmetic shared by loco_suite's fan casts, in MuJoCo's order of operations
 * (engine_ray.c), so that results match mj_multiRay's bit for bit; plus conservative culling
 * tests, which only decide what is tested and need not round as MuJoCo does. */
#ifndef LOCO_SUITE_RAY_MATH_H_
#define LOCO_SUITE_RAY_MATH_H_

#include <math.h>

#define MIN_VAL 1e-15      /* mjMINVAL */
#define SLACK_M 1e-6       /* margin of the culling tests, against round-off */


static inline double dot3(const double a[3], const double b[3]) {
  return a[0]*b[0] + a[1]*b[1] + a[2]*b[2];
}

static inline void normalize3(double v[3]) {
  double norm = sqrt(v[0]*v[0] + v[1]*v[1] + v[2]*v[2]);
  if (norm < MIN_VAL) {
    v[0] = 1; v[1] = 0; v[2] = 0;
  } else {
    double inv = 1/norm;
    v[0] *= inv; v[1] *= inv; v[2] *= inv;
  }
}

static inline void cross3(double res[3], const double a[3], const double b[3]) {
  double r0 = a[1]*b[2] - a[2]*b[1];
  double r1 = a[2]*b[0] - a[0]*b[2];
  double r2 = a[0]*b[1] - a[1]*b[0];
  res[0] = r0; res[1] = r1; res[2] = r2;
}

/* Point and direction in the frame (pos, mat): mat' (pnt - pos) and mat' vec. */
static inline void to_frame(const double pos[3], const double mat[9], const double pnt[3],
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
static inline int meets_sphere(const double pos[3], double r2, const double pnt[3],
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
static inline double box_hit(const double pos[3], const double mat[9], const double size[3],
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
static inline double triangle_hit(double v[3][3], const double lpnt[3], const double lvec[3],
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
static inline int slab(double p, double v, double inv_v, double a, double b, double* lo,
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

/* Plane's front face, as MuJoCo's ray_plane (a miss: -1). */
static inline double plane_hit(const double pos[3], const double mat[9], const double size[3],
                        const double pnt[3], const double vec[3]) {
  double lpnt[3], lvec[3];
  to_frame(pos, mat, pnt, vec, lpnt, lvec);
  if (lvec[2] > -MIN_VAL) return -1;
  double x = -lpnt[2] / lvec[2];
  if (x < 0) return -1;
  double p0 = lpnt[0] + x*lvec[0], p1 = lpnt[1] + x*lvec[1];
  if ((size[0] <= 0 || fabs(p0) <= size[0]) && (size[1] <= 0 || fabs(p1) <= size[1])) return x;
  return -1;
}

/* Box, as ray_casting.box_distances: MuJoCo's face test on the one face per axis that can be
 * nearest (entry from outside, exit from inside) (a miss: -1). */
static inline double box_ahead_hit(const double pos[3], const double mat[9], const double size[3],
                            const double pnt[3], const double vec[3]) {
  static const int other[3][2] = {{1, 2}, {0, 2}, {0, 1}};
  double lpnt[3], lvec[3];
  to_frame(pos, mat, pnt, vec, lpnt, lvec);
  int inside = fabs(lpnt[0]) <= size[0] && fabs(lpnt[1]) <= size[1] && fabs(lpnt[2]) <= size[2];
  double x = -1;
  for (int i = 0; i < 3; i++) {
    double v = lvec[i];
    if (!(fabs(v) > MIN_VAL)) continue;
    double ahead = ((v > 0) == inside) ? size[i] - lpnt[i] : -size[i] - lpnt[i];
    double sol = ahead / v;
    if (!(sol >= 0)) continue;
    int a = other[i][0], b = other[i][1];
    if (fabs(lpnt[a] + sol*lvec[a]) <= size[a] && fabs(lpnt[b] + sol*lvec[b]) <= size[b]) {
      if (x < 0 || sol < x) x = sol;
    }
  }
  return x;
}

/* Whether the ray can enter the world box [lo, hi] (widened by SLACK_M); inv = 1 / vec. */
static inline int may_enter(const double lo[3], const double hi[3], const double pnt[3],
                     const double vec[3], const double inv[3]) {
  double t_lo = 0, t_hi = INFINITY;
  for (int j = 0; j < 3; j++) {
    double a = lo[j] - SLACK_M, b = hi[j] + SLACK_M;
    if (fabs(vec[j]) <= MIN_VAL) {
      if (pnt[j] < a || pnt[j] > b) return 0;
      continue;
    }
    double ta = (a - pnt[j]) * inv[j], tb = (b - pnt[j]) * inv[j];
    t_lo = MAX2(t_lo, MIN2(ta, tb));
    t_hi = MIN2(t_hi, MAX2(ta, tb));
  }
  return t_lo <= t_hi;
}

/* Whether any ray of a fan can enter the world box [lo, hi] (widened by SLACK_M): the fan
 * from pnt descends, its rays' xy travel per metre of descent filling the rectangle `slopes`
 * (x_lo, x_hi, y_lo, y_hi) of the yaw frame (cos_yaw, sin_yaw); over the depths of the box's
 * height range its xy extent is four numbers. The C twin of BatchRayCaster._reachable. */
static inline int fan_reaches(const double pnt[3], double cos_yaw, double sin_yaw,
                              const double slopes[4], const double lo[3], const double hi[3]) {
  double near = MAX2(pnt[2] - (hi[2] + SLACK_M), 0.0), far = pnt[2] - (lo[2] - SLACK_M);
  if (far < 0) return 0;
  double c = cos_yaw, s = sin_yaw;
  double x_lo = MIN2(c*slopes[0], c*slopes[1]) + MIN2(-s*slopes[2], -s*slopes[3]);
  double x_hi = MAX2(c*slopes[0], c*slopes[1]) + MAX2(-s*slopes[2], -s*slopes[3]);
  double y_lo = MIN2(s*slopes[0], s*slopes[1]) + MIN2(c*slopes[2], c*slopes[3]);
  double y_hi = MAX2(s*slopes[0], s*slopes[1]) + MAX2(c*slopes[2], c*slopes[3]);
  return hi[0] + SLACK_M >= pnt[0] + MIN2(x_lo*near, x_lo*far)
      && lo[0] - SLACK_M <= pnt[0] + MAX2(x_hi*near, x_hi*far)
      && hi[1] + SLACK_M >= pnt[1] + MIN2(y_lo*near, y_lo*far)
      && lo[1] - SLACK_M <= pnt[1] + MAX2(y_hi*near, y_hi*far);
}

/* Keeps the nearer hit of a ray (mj_multiRay's loop over geoms in id order: the lower id at
 * equal distances); -1 marks "no hit yet". */
static inline void keep_nearest(double dist, int id, double* best, int* best_id) {
  if (dist < 0) return;
  if (*best < 0 || dist < *best || (dist == *best && id < *best_id)) {
    *best = dist;
    *best_id = id;
  }
}

#endif  /* LOCO_SUITE_RAY_MATH_H_ */
