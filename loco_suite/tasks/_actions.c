/* The action pipeline of loco_suite.tasks.actions for n robots, one control step in one call.
 *
 * loco_suite.tasks.actions documents the chain (paper Sec. "Setup of Simulation"): NaN held,
 * clip, offset, the Butterworth low-pass as a transposed direct-form II step, the rate limit
 * about the measured joints, and the joint-range bounds. Every operation is numpy's, in its
 * order (numpy_math.h), with no fused multiply-adds.
 */
#include "numpy_math.h"

#include <math.h>

#define MAX_ORDER 8


PyDoc_STRVAR(step_doc,
"step(action, current_q, state, previous, offset, b, a, bounds, clip_rad, rate_limit_rad,\n"
"     flags, out) -> int\n\n"
"PD targets of m rows of k joints into out (m, k) from action (m, k) rad, updating the\n"
"filter state (order, m, k) and previous targets (m, k) in place. offset (k,); b, a the\n"
"filter's (order + 1,) coefficients, a[0] = 1; bounds (2, k) low/high (read with flags & 4);\n"
"flags: 1 filter, 2 rate limit, 4 bounds. NaN joints hold their target and filter state.\n"
"Returns the number of non-finite action entries. All float64, C-contiguous.");

static PyObject* step(PyObject* self, PyObject* args) {
  Py_buffer b[9];
  double clip_rad, rate_limit_rad;
  int flags;
  if (!PyArg_ParseTuple(args, "y*y*w*w*y*y*y*y*ddiw*", &b[0], &b[1], &b[2], &b[3], &b[4],
                        &b[5], &b[6], &b[7], &clip_rad, &rate_limit_rad, &flags, &b[8]))
    return NULL;
  const Py_ssize_t k = b[4].len / (Py_ssize_t)sizeof(double);
  const Py_ssize_t size = b[0].len / (Py_ssize_t)sizeof(double);
  const Py_ssize_t order = b[5].len / (Py_ssize_t)sizeof(double) - 1;
  long sanitised = -1;
  if (k < 1 || size % k || order < 1 || order > MAX_ORDER) {
    PyErr_SetString(PyExc_ValueError, "action (m, k) with k offsets and a filter of order "
                    "1..8");
  } else if (check_doubles(&b[1], size, "current_q") && check_doubles(&b[2], order * size, "state")
             && check_doubles(&b[3], size, "previous") && check_doubles(&b[6], order + 1, "a")
             && check_doubles(&b[7], (flags & 4) ? 2 * k : b[7].len / (Py_ssize_t)sizeof(double),
                      "bounds")
             && check_doubles(&b[8], size, "out")) {
    const double *action = b[0].buf, *q = b[1].buf, *offset = b[4].buf, *fb = b[5].buf,
                 *fa = b[6].buf, *bounds = b[7].buf;
    double *state = b[2].buf, *previous = b[3].buf, *out = b[8].buf;
    sanitised = 0;
    for (Py_ssize_t e = 0; e < size; e++) {
      const double x_in = action[e];
      const int is_nan = x_in != x_in;
      if (!isfinite(x_in)) sanitised++;
      const Py_ssize_t joint = e % k;
      double command = np_clip(is_nan ? 0.0 : x_in, -clip_rad, clip_rad) + offset[joint];
      if (flags & 1) {
        const double y = fb[0] * command + state[e];
        if (!is_nan) {
          for (Py_ssize_t i = 0; i < order; i++) {
            const double carry = i + 1 < order ? state[(i + 1) * size + e] : 0.0;
            state[i * size + e] = (fb[i + 1] * command - fa[i + 1] * y) + carry;
          }
        }
        command = y;
      }
      double target = is_nan ? previous[e] : command;
      if (flags & 2) target = np_clip(target, q[e] - rate_limit_rad, q[e] + rate_limit_rad);
      if (flags & 4) target = np_clip(target, bounds[joint], bounds[k + joint]);
      previous[e] = target;
      out[e] = target;
    }
  }
  for (int i = 0; i < 9; i++) PyBuffer_Release(&b[i]);
  return sanitised < 0 ? NULL : PyLong_FromLong(sanitised);
}

static PyMethodDef methods[] = {
    {"step", step, METH_VARARGS, step_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_actions",
    "The action pipeline's step over n robots (loco_suite.tasks.actions).", -1, methods,
};

PyMODINIT_FUNC PyInit__actions(void) { return PyModule_Create(&module); }
