/* Elements of one float64 array of each of many MjData, read or written in one call.
 *
 * A batch of sub-envs keeps one MjData each, so numpy needs one indexing operation per
 * sub-env and array (~1-3 us each, ~10 per sub-env and control step). `gather` and `scatter`
 * copy the elements of all sub-envs at once from the arrays' base addresses, which
 * loco_suite.simulation.data_rows takes from live numpy views and checks the indices against.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdint.h>

/* The shapes both calls share: n addresses, k indices per row (shared or one set per row). */
typedef struct {
  Py_buffer addresses, indices, values;
  Py_ssize_t n, k;
  int per_row;  /* whether indices holds n x k entries (else k, shared) */
} Rows;

static void release(Rows* r) {
  PyBuffer_Release(&r->addresses);
  PyBuffer_Release(&r->indices);
  PyBuffer_Release(&r->values);
}

static int parse(PyObject* args, const char* format, Rows* r) {
  if (!PyArg_ParseTuple(args, format, &r->addresses, &r->indices, &r->values)) return 0;
  r->n = r->addresses.len / (Py_ssize_t)sizeof(uint64_t);
  Py_ssize_t values = r->values.len / (Py_ssize_t)sizeof(double);
  Py_ssize_t indices = r->indices.len / (Py_ssize_t)sizeof(Py_ssize_t);
  if (r->addresses.len % sizeof(uint64_t) || r->values.len % sizeof(double)
      || r->indices.len % sizeof(Py_ssize_t) || (r->n == 0 ? values != 0 : values % r->n)) {
    PyErr_SetString(PyExc_ValueError,
                    "addresses (uint64, n), indices (intp) and values (float64, n x k) "
                    "must have whole elements, n x k values");
    release(r);
    return 0;
  }
  r->k = r->n ? values / r->n : 0;
  r->per_row = r->n > 1 && indices == r->n * r->k;
  if (!r->per_row && indices != r->k) {
    PyErr_Format(PyExc_ValueError, "indices: expected %zd or %zd entries, got %zd", r->k,
                 r->n * r->k, indices);
    release(r);
    return 0;
  }
  return 1;
}

/* Copies between values[i, j] and element indices[j] (or indices[i, j]) of array i. */
static PyObject* copy_rows(PyObject* args, const char* format, int to_arrays) {
  Rows r;
  if (!parse(args, format, &r)) return NULL;
  const uint64_t* addresses = r.addresses.buf;
  const Py_ssize_t* indices = r.indices.buf;
  double* values = r.values.buf;  /* written only when gathering (parsed writable then) */
  for (Py_ssize_t i = 0; i < r.n; i++) {
    double* array = (double*)(uintptr_t)addresses[i];
    const Py_ssize_t* row = indices + (r.per_row ? i * r.k : 0);
    double* value = values + i * r.k;
    for (Py_ssize_t j = 0; j < r.k; j++) {
      if (to_arrays) {
        array[row[j]] = value[j];
      } else {
        value[j] = array[row[j]];
      }
    }
  }
  release(&r);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(gather_doc,
"gather(addresses, indices, out) -> None\n\n"
"out[i, j] = array_i[indices[j]] (or indices[i, j]) for the float64 arrays at addresses[i]\n"
"(uint64, (n,)); out is float64 (n, k). The indices are not checked: data_rows.DataRows\n"
"checks them against each array once.");

static PyObject* gather(PyObject* self, PyObject* args) { return copy_rows(args, "y*y*w*", 0); }

PyDoc_STRVAR(scatter_doc,
"scatter(addresses, indices, values) -> None\n\n"
"array_i[indices[j]] (or indices[i, j]) = values[i, j] for the float64 arrays at\n"
"addresses[i] (uint64, (n,)); values is float64 (n, k). The indices are not checked.");

static PyObject* scatter(PyObject* self, PyObject* args) { return copy_rows(args, "y*y*y*", 1); }

static PyMethodDef methods[] = {
  {"gather", gather, METH_VARARGS, gather_doc},
  {"scatter", scatter, METH_VARARGS, scatter_doc},
  {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
  PyModuleDef_HEAD_INIT, "_data_rows",
  "Elements of one float64 array of each of many MjData, read or written in one call.", -1,
  methods,
};

PyMODINIT_FUNC PyInit__data_rows(void) { return PyModule_Create(&module); }
