/* The CPG's four coupled Hopf oscillators (paper Eqs. (3)-(4)) of n envs, one control step.
 *
 * loco_suite.tasks.cpg documents the maths and the integrators; loco_suite.tasks.reference
 * keeps the rolling look-ahead buffer that `step` advances. One implementation serves one
 * env (a composer task) and a batch: numpy's per-call overhead on 4 oscillators costs more
 * than the arithmetic, so the whole step (offset ramp, integration, contacts) is one call.
 * The arithmetic is CPython's complex arithmetic written out (product (ac - bd, ad + bc),
 * exp(i x) = (cos x, sin x)), in the same order, so a scalar re-derivation gives its bits.
 */
#include "numpy_math.h"

#include <math.h>

#define NUM_LEGS 4
#define MAX_EXPONENT 60.0 /* |b y| clipped: exp(60) ~ 1e26 saturates the switch, no overflow */

typedef struct {
  double h;          /* substep (s) */
  int substeps;
  double alpha, mu2, b, coupling;
  int exponential;   /* 1: exact rotation exp(-i w h) (split step); 0: Euler */
} Params;

/* One control step of one env's oscillators z (re, im interleaved, 4 legs) in place. */
static void advance_env(double* z, double frequency_hz, double duty_factor,
                        const double* rotors, const Params* p) {
  const double stance = M_PI * frequency_hz / duty_factor;
  const double swing = M_PI * frequency_hz / (1.0 - duty_factor);
  double next[2 * NUM_LEGS];
  for (int s = 0; s < p->substeps; s++) {
    /* pooled = sum_j z_j conj(rotor_j) */
    double pooled_re = 0.0, pooled_im = 0.0;
    for (int j = 0; j < NUM_LEGS; j++) {
      const double zr = z[2 * j], zi = z[2 * j + 1];
      const double rr = rotors[2 * j], ri = -rotors[2 * j + 1];
      const double re = zr * rr - zi * ri, im = zr * ri + zi * rr;
      if (j == 0) {
        pooled_re = re;
        pooled_im = im;
      } else {
        pooled_re += re;
        pooled_im += im;
      }
    }
    for (int i = 0; i < NUM_LEGS; i++) {
      const double zr = z[2 * i], zi = z[2 * i + 1];
      const double rr = rotors[2 * i], ri = rotors[2 * i + 1];
      double by = p->b * zi;
      if (by < -MAX_EXPONENT) by = -MAX_EXPONENT;
      else if (by > MAX_EXPONENT) by = MAX_EXPONENT;
      const double e = exp(-by);
      const double w = (stance + swing * e) / (1.0 + e);
      const double growth = p->alpha * (p->mu2 - (zr * zr + zi * zi));
      const double coupling_re = p->coupling * ((rr * pooled_re - ri * pooled_im) - zr);
      const double coupling_im = p->coupling * ((rr * pooled_im + ri * pooled_re) - zi);
      if (p->exponential) {
        const double ar = zr + p->h * (growth * zr + coupling_re);
        const double ai = zi + p->h * (growth * zi + coupling_im);
        const double angle = -w * p->h;
        const double c = cos(angle), sn = sin(angle);
        next[2 * i] = ar * c - ai * sn;
        next[2 * i + 1] = ar * sn + ai * c;
      } else {
        const double dr = (growth * zr - (-w) * zi) + coupling_re;
        const double di = (growth * zi + (-w) * zr) + coupling_im;
        next[2 * i] = zr + p->h * dr;
        next[2 * i + 1] = zi + p->h * di;
      }
    }
    for (int k = 0; k < 2 * NUM_LEGS; k++) z[k] = next[k];
  }
}

/* +1.0 (stance) where atan2(y, x) > 0, i.e. y > 0, or y == 0 with x < 0; else -1.0. */
static double contact(const double* z_leg) {
  return (z_leg[1] > 0.0 || (z_leg[1] == 0.0 && z_leg[0] < 0.0)) ? 1.0 : -1.0;
}

static int parse_params(PyObject* tuple, Params* p) {
  return PyArg_ParseTuple(tuple, "diddddp;params: (h_s, substeps, alpha, mu2, b, coupling, "
                          "exponential)", &p->h, &p->substeps, &p->alpha, &p->mu2, &p->b,
                          &p->coupling, &p->exponential);
}

PyDoc_STRVAR(advance_doc,
"advance(z, frequency_hz, duty_factor, rotors, params) -> None\n\n"
"One control step of n envs' oscillators in place. z: complex128 (n, 4), written;\n"
"frequency_hz, duty_factor: float64 (n,); rotors: complex128 (n, 4), exp(i phase offsets);\n"
"params: (h_s, substeps, alpha, mu2, b, coupling, exponential). Contiguous, unchecked values.");

static PyObject* advance(PyObject* self, PyObject* args) {
  Py_buffer z, frequency, duty, rotors;
  PyObject* params;
  Params p;
  if (!PyArg_ParseTuple(args, "w*y*y*y*O!", &z, &frequency, &duty, &rotors, &PyTuple_Type,
                        &params))
    return NULL;
  PyObject* result = NULL;
  const Py_ssize_t n = frequency.len / (Py_ssize_t)sizeof(double);
  if (parse_params(params, &p) && check_doubles(&z, 8 * n, "z") && check_doubles(&duty, n, "duty_factor")
      && check_doubles(&rotors, 8 * n, "rotors")) {
    double* zs = z.buf;
    const double *f = frequency.buf, *d = duty.buf, *r = rotors.buf;
    for (Py_ssize_t i = 0; i < n; i++) advance_env(zs + 8 * i, f[i], d[i], r + 8 * i, &p);
    result = Py_None;
    Py_INCREF(result);
  }
  PyBuffer_Release(&z);
  PyBuffer_Release(&frequency);
  PyBuffer_Release(&duty);
  PyBuffer_Release(&rotors);
  return result;
}

PyDoc_STRVAR(step_doc,
"step(z, offsets, rotors, contacts, frequency_hz, duty_factor, target_offsets,\n"
"     max_offset_step_rad, params) -> None\n\n"
"One step of n rolling reference buffers, in place: each env's phase offsets (float64\n"
"(n, 4)) move toward target_offsets the shorter way, by at most max_offset_step_rad (then\n"
"its rotors, complex128 (n, 4), are exp(i offsets)); its oscillators z (complex128 (n, 4),\n"
"the horizon's end) take one control step; its contacts (float64 (n, H + 1, 4)) drop the\n"
"oldest row and append the new state's.");

static PyObject* step(PyObject* self, PyObject* args) {
  Py_buffer z, offsets, rotors, contacts, frequency, duty, targets;
  double max_step;
  PyObject* params;
  Params p;
  if (!PyArg_ParseTuple(args, "w*w*w*w*y*y*y*dO!", &z, &offsets, &rotors, &contacts,
                        &frequency, &duty, &targets, &max_step, &PyTuple_Type, &params))
    return NULL;
  PyObject* result = NULL;
  const Py_ssize_t n = frequency.len / (Py_ssize_t)sizeof(double);
  const Py_ssize_t rows = n ? contacts.len / (Py_ssize_t)sizeof(double) / n / NUM_LEGS : 0;
  if (parse_params(params, &p) && check_doubles(&z, 8 * n, "z") && check_doubles(&offsets, 4 * n, "offsets")
      && check_doubles(&rotors, 8 * n, "rotors") && check_doubles(&duty, n, "duty_factor")
      && check_doubles(&targets, 4 * n, "target_offsets")
      && check_doubles(&contacts, n * (rows > 1 ? rows : 1) * NUM_LEGS, "contacts")) {
    double *zs = z.buf, *off = offsets.buf, *rot = rotors.buf, *con = contacts.buf;
    const double *f = frequency.buf, *d = duty.buf, *target = targets.buf;
    for (Py_ssize_t i = 0; i < n; i++) {
      double* offset = off + 4 * i;
      double* rotor = rot + 8 * i;
      for (int leg = 0; leg < NUM_LEGS; leg++) {
        double move = remainder(target[4 * i + leg] - offset[leg], 2.0 * M_PI);
        if (move < -max_step) move = -max_step;
        else if (move > max_step) move = max_step;
        if (move != 0.0) {  /* a gait transition: this leg's offset and rotor move */
          offset[leg] += move;
          rotor[2 * leg] = cos(offset[leg]);
          rotor[2 * leg + 1] = sin(offset[leg]);
        }
      }
      double* zi = zs + 8 * i;
      advance_env(zi, f[i], d[i], rotor, &p);
      double* row = con + i * rows * NUM_LEGS;
      memmove(row, row + NUM_LEGS, (size_t)(rows - 1) * NUM_LEGS * sizeof(double));
      for (int leg = 0; leg < NUM_LEGS; leg++)
        row[(rows - 1) * NUM_LEGS + leg] = contact(zi + 2 * leg);
    }
    result = Py_None;
    Py_INCREF(result);
  }
  PyBuffer_Release(&z);
  PyBuffer_Release(&offsets);
  PyBuffer_Release(&rotors);
  PyBuffer_Release(&contacts);
  PyBuffer_Release(&frequency);
  PyBuffer_Release(&duty);
  PyBuffer_Release(&targets);
  return result;
}

PyDoc_STRVAR(contacts_doc,
"contacts(z, out) -> None\n\n"
"out[i, leg] = +1.0 (stance) where atan2(y, x) > 0 for z = x + i y, else -1.0 (swing);\n"
"z: complex128 (n, 4); out: float64 (n, 4).");

static PyObject* contacts(PyObject* self, PyObject* args) {
  Py_buffer z, out;
  if (!PyArg_ParseTuple(args, "y*w*", &z, &out)) return NULL;
  PyObject* result = NULL;
  const Py_ssize_t legs = out.len / (Py_ssize_t)sizeof(double);
  if (check_doubles(&z, 2 * legs, "z")) {
    const double* zs = z.buf;
    double* o = out.buf;
    for (Py_ssize_t k = 0; k < legs; k++) o[k] = contact(zs + 2 * k);
    result = Py_None;
    Py_INCREF(result);
  }
  PyBuffer_Release(&z);
  PyBuffer_Release(&out);
  return result;
}

static PyMethodDef methods[] = {
  {"advance", advance, METH_VARARGS, advance_doc},
  {"contacts", contacts, METH_VARARGS, contacts_doc},
  {"step", step, METH_VARARGS, step_doc},
  {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
  PyModuleDef_HEAD_INIT, "_hopf",
  "The CPG's coupled Hopf oscillators of n envs, one control step per call.", -1, methods,
};

PyMODINIT_FUNC PyInit__hopf(void) { return PyModule_Create(&module); }
