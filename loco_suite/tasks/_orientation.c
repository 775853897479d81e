/* The trunk's orientation from n unit quaternions (w, x, y, z), one call for all it is read as.
 *
 * loco_suite.tasks.orientation documents the quantities; this kernel is their arithmetic:
 * roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll), with libm's atan2 and asin, as Python's
 * math module), the rotation matrix's elements (R20, R21), (R00, R10) and R22. No fused
 * multiply-adds (-ffp-contract=off), so the bits are those of the same expressions in numpy.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>

#define COLUMNS 8 /* roll, pitch, yaw, R20, R21, R00, R10, R22 */

PyDoc_STRVAR(frame_doc,
"frame(quats, out) -> None\n\n"
"quats: float64 (n, 4) unit quaternions (w, x, y, z); out: float64 (n, 8), written with\n"
"roll, pitch, yaw (rad), R20, R21, R00, R10, R22. Both C-contiguous.");

static PyObject* frame(PyObject* self, PyObject* args) {
  Py_buffer quats, out;
  if (!PyArg_ParseTuple(args, "y*w*", &quats, &out)) return NULL;
  const Py_ssize_t n = quats.len / (Py_ssize_t)(4 * sizeof(double));
  if (quats.len != n * 4 * (Py_ssize_t)sizeof(double)
      || out.len != n * COLUMNS * (Py_ssize_t)sizeof(double)) {
    PyErr_Format(PyExc_ValueError, "quats (n, 4) and out (n, %d) float64: got %zd and %zd "
                 "bytes", COLUMNS, quats.len, out.len);
    PyBuffer_Release(&quats);
    PyBuffer_Release(&out);
    return NULL;
  }
  const double* q = quats.buf;
  double* o = out.buf;
  for (Py_ssize_t i = 0; i < n; i++, q += 4, o += COLUMNS) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    double sin_pitch = 2.0 * (w * y - x * z);
    sin_pitch = sin_pitch > -1.0 ? sin_pitch : -1.0; /* Python's min(1, max(-1, v)) */
    sin_pitch = sin_pitch < 1.0 ? sin_pitch : 1.0;
    o[0] = atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    o[1] = asin(sin_pitch);
    o[2] = atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
    o[3] = 2.0 * (x * z - w * y);
    o[4] = 2.0 * (y * z + w * x);
    o[5] = 1.0 - 2.0 * (y * y + z * z);
    o[6] = 2.0 * (x * y + w * z);
    o[7] = 1.0 - 2.0 * (x * x + y * y);
  }
  PyBuffer_Release(&quats);
  PyBuffer_Release(&out);
  Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"frame", frame, METH_VARARGS, frame_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_orientation",
    "The trunk's orientation from quaternions (loco_suite.tasks.orientation).", -1, methods,
};

PyMODINIT_FUNC PyInit__orientation(void) { return PyModule_Create(&module); }
