/* numpy's elementwise rules in C, for the task's kernels (tasks/_*.c), so their bits are numpy's.
 *
 * `np_maximum` is the `maximum` ufunc (a NaN in either passes; `a` kept when equal), `np_clip`
 * numpy's `clip` (`max(x, low)` then `min(., high)`, each keeping the bound when equal, a NaN
 * passed on), `reduce_sum` `add.reduce` over a contiguous run (numpy's pairwise sum: from 0.0
 * below eight terms, eight accumulators from eight; k < 128). `check_doubles` names a buffer
 * that does not hold the doubles a kernel expects.
 */
#ifndef LOCO_SUITE_TASKS_NUMPY_MATH_H_
#define LOCO_SUITE_TASKS_NUMPY_MATH_H_

#define PY_SSIZE_T_CLEAN
#include <Python.h>

static inline double np_maximum(double a, double b) {
  return (a >= b || a != a) ? a : b;
}

static inline double np_clip(double x, double low, double high) {
  if (x != x) return x;
  const double r = x > low ? x : low;
  return (r != r || r < high) ? r : high;
}

static inline double reduce_sum(const double* a, Py_ssize_t k) {
  if (k < 8) {
    double res = 0.0;
    for (Py_ssize_t i = 0; i < k; i++) res += a[i];
    return res;
  }
  double r[8];
  for (int j = 0; j < 8; j++) r[j] = a[j];
  Py_ssize_t i = 8;
  for (; i < k - k % 8; i += 8)
    for (int j = 0; j < 8; j++) r[j] += a[i + j];
  double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
  for (; i < k; i++) res += a[i];
  return res;
}

static inline int check_doubles(const Py_buffer* b, Py_ssize_t count, const char* name) {
  if (b->len != count * (Py_ssize_t)sizeof(double)) {
    PyErr_Format(PyExc_ValueError, "%s: expected %zd float64 values, got %zd bytes", name,
                 count, b->len);
    return 0;
  }
  return 1;
}

#endif  /* LOCO_SUITE_TASKS_NUMPY_MATH_H_ */
