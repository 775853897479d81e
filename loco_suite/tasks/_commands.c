/* The steering target of loco_suite.tasks.commands for n envs in one call.
 *
 * loco_suite.tasks.commands documents the law (`steering_displacement`): forward speed x dt,
 * and the lateral pull back to the commanded line bounded by a fraction of that step. The
 * arithmetic is numpy's in its order (numpy_math.h), with no fused multiply-adds.
 */
#include "numpy_math.h"

PyDoc_STRVAR(steering_doc,
"steering(base, speed_mps, lateral_m, control_dt_s, pull, lateral_fraction, out) -> None\n\n"
"Each env's target displacement (m, world frame) into out (n, 2): dx = speed dt, dy =\n"
"clip((lateral - y) pull, +-lateral_fraction dx), pull = dt / tau. base (n, k >= 2) holds each\n"
"env's x, y first; speed_mps, lateral_m (n,). float64, C-contiguous.");

static PyObject* steering(PyObject* self, PyObject* args) {
  Py_buffer base, speed, lateral, out;
  double dt, pull, fraction;
  if (!PyArg_ParseTuple(args, "y*y*y*dddw*", &base, &speed, &lateral, &dt, &pull, &fraction,
                        &out))
    return NULL;
  const Py_ssize_t n = speed.len / (Py_ssize_t)sizeof(double);
  const Py_ssize_t k = n ? base.len / (Py_ssize_t)sizeof(double) / n : 2;
  PyObject* result = NULL;
  if (k < 2 || base.len != n * k * (Py_ssize_t)sizeof(double) || lateral.len != speed.len
      || out.len != 2 * speed.len) {
    PyErr_SetString(PyExc_ValueError, "base (n, >= 2), speed_mps and lateral_m (n,), out (n, 2)");
  } else {
    const double *b = base.buf, *v = speed.buf, *line = lateral.buf;
    double* o = out.buf;
    for (Py_ssize_t i = 0; i < n; i++) {
      const double dx = v[i] * dt, bound = fraction * dx, low = -bound;
      const double x = (line[i] - b[k * i + 1]) * pull;
      o[2 * i] = dx;
      o[2 * i + 1] = np_clip(x, low, bound);
    }
    result = Py_None;
    Py_INCREF(result);
  }
  PyBuffer_Release(&base);
  PyBuffer_Release(&speed);
  PyBuffer_Release(&lateral);
  PyBuffer_Release(&out);
  return result;
}

static PyMethodDef methods[] = {
    {"steering", steering, METH_VARARGS, steering_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_commands",
    "The steering target of n envs (loco_suite.tasks.commands).", -1, methods,
};

PyMODINIT_FUNC PyInit__commands(void) { return PyModule_Create(&module); }
