/* The reward terms of loco_suite.tasks.rewards over n rows, one call per term.
 *
 * loco_suite.tasks.rewards documents the maths (paper Sec. "Reward Design") and checks the
 * shapes; these kernels are its arithmetic, each result weighted as reward_terms weights it,
 * (weight * r) * scale. numpy's per-call overhead on a few rows costs more than the
 * arithmetic, so each term is one call. Every operation is numpy's, in its order (sums,
 * `maximum` and `clip` as numpy_math.h), libm's exp and atan2 (which numpy's baseline build
 * calls), and no fused multiply-adds (-ffp-contract=off).
 */
#include "numpy_math.h"

#include <math.h>

#define NUM_LEGS 4
#define MIN_TARGET_NORM 1e-9 /* rewards.MIN_TARGET_NORM */

static Py_ssize_t rows_of(const Py_buffer* out) {
  return out->len / (Py_ssize_t)sizeof(double);
}

static void release(Py_buffer* buffers, int count) {
  for (int i = 0; i < count; i++) PyBuffer_Release(&buffers[i]);
}

PyDoc_STRVAR(velocity_doc,
"velocity(displacement, target, out, c_alpha, c_beta, overshoot_band, overshoot_penalty,\n"
"         weight, scale)\n\n"
"weight * r_v * scale of n rows into out (n,): displacement, target (n, 2) float64.");

static PyObject* velocity(PyObject* self, PyObject* args) {
  Py_buffer b[3];
  double c_alpha, c_beta, band, penalty, weight, scale;
  if (!PyArg_ParseTuple(args, "y*y*w*dddddd", &b[0], &b[1], &b[2], &c_alpha, &c_beta, &band,
                        &penalty, &weight, &scale))
    return NULL;
  const Py_ssize_t n = rows_of(&b[2]);
  if (!check_doubles(&b[0], 2 * n, "displacement") || !check_doubles(&b[1], 2 * n, "target")) {
    release(b, 3);
    return NULL;
  }
  const double *d = b[0].buf, *t = b[1].buf;
  double* out = b[2].buf;
  for (Py_ssize_t i = 0; i < n; i++, d += 2, t += 2) {
    const double t_norm = sqrt((0.0 + t[0] * t[0]) + t[1] * t[1]);
    const int valid = t_norm >= MIN_TARGET_NORM;
    const double safe = valid ? t_norm : 1.0;
    const double proj = ((0.0 + d[0] * t[0]) + d[1] * t[1]) / safe;
    const double diff = (proj - t_norm) / safe;
    const int under = diff < 0.0, over = diff >= 0.0 && diff < band;
    const double u = under ? diff : 0.0, o = over ? diff : 0.0;
    const double gauss = exp(-c_alpha * (u * u));
    const double bump = exp(1.0 - 1.0 / (1.0 - c_beta * (o * o)));
    double reward = under ? gauss : (over ? bump : 0.0);
    if (penalty > 0.0) reward = reward - penalty * np_maximum(diff, 0.0);
    out[i] = (weight * (valid ? reward : 0.0)) * scale;
  }
  release(b, 3);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(stability_doc,
"stability(up, out, signed_sum, weight, scale)\n\n"
"weight * r_s * scale of n rows into out (n,): up (n, 2) float64; -||up|| or, with signed_sum, -|up_0 + up_1|.");

static PyObject* stability(PyObject* self, PyObject* args) {
  Py_buffer b[2];
  int signed_sum;
  double weight, scale;
  if (!PyArg_ParseTuple(args, "y*w*pdd", &b[0], &b[1], &signed_sum, &weight, &scale))
    return NULL;
  const Py_ssize_t n = rows_of(&b[1]);
  if (!check_doubles(&b[0], 2 * n, "up")) {
    release(b, 2);
    return NULL;
  }
  const double* u = b[0].buf;
  double* out = b[1].buf;
  for (Py_ssize_t i = 0; i < n; i++, u += 2)
    out[i] = (weight * (signed_sum ? -fabs(u[0] + u[1])
                                   : -sqrt((0.0 + u[0] * u[0]) + u[1] * u[1]))) * scale;
  release(b, 2);
  Py_RETURN_NONE;
}

/* From s = sum_j a[i, j] b[i, j] (k columns; numpy's `add.reduce(a * b, -1)`): out[i] =
 * weight * (sign |s| or s / sign) * scale. */
static PyObject* row_dot(PyObject* args, Py_ssize_t k, double sign, int absolute) {
  Py_buffer b[3];
  double weight, scale;
  if (!PyArg_ParseTuple(args, "y*y*w*dd", &b[0], &b[1], &b[2], &weight, &scale)) return NULL;
  const Py_ssize_t n = rows_of(&b[2]);
  if (!check_doubles(&b[0], k * n, "a") || !check_doubles(&b[1], k * n, "b")) {
    release(b, 3);
    return NULL;
  }
  const double *x = b[0].buf, *y = b[1].buf;
  double* out = b[2].buf;
  double products[16];
  for (Py_ssize_t i = 0; i < n; i++, x += k, y += k) {
    for (Py_ssize_t j = 0; j < k; j++) products[j] = x[j] * y[j];
    const double sum = reduce_sum(products, k);
    out[i] = (weight * (absolute ? sign * fabs(sum) : sum / sign)) * scale;
  }
  release(b, 3);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(contact_doc,
"contact(ground_fraction, ref_contacts, out, weight, scale)\n\n"
"weight * r_f * scale of n rows into out (n,): sum_i g_i f_i / 4 of (n, 4) float64 arrays.");

static PyObject* contact(PyObject* self, PyObject* args) {
  return row_dot(args, NUM_LEGS, NUM_LEGS, 0);
}

PyDoc_STRVAR(energy_doc,
"energy(torque, joint_vel, out, weight, scale)\n\n"
"weight * r_e * scale of n rows into out (n,): -|tau . qdot| of (n, 12) float64 arrays.");

static PyObject* energy(PyObject* self, PyObject* args) {
  return row_dot(args, 12, -1.0, 1);
}

PyDoc_STRVAR(heading_doc,
"heading(heading, target, out, weight, scale)\n\n"
"weight * r_h * scale of n rows into out (n,): -|atan2(h x t, h . t)| of (n, 2) float64, 0 where |t| ~ 0.");

static PyObject* heading(PyObject* self, PyObject* args) {
  Py_buffer b[3];
  double weight, scale;
  if (!PyArg_ParseTuple(args, "y*y*w*dd", &b[0], &b[1], &b[2], &weight, &scale)) return NULL;
  const Py_ssize_t n = rows_of(&b[2]);
  if (!check_doubles(&b[0], 2 * n, "heading") || !check_doubles(&b[1], 2 * n, "target")) {
    release(b, 3);
    return NULL;
  }
  const double *h = b[0].buf, *t = b[1].buf;
  double* out = b[2].buf;
  for (Py_ssize_t i = 0; i < n; i++, h += 2, t += 2) {
    const double cross = h[0] * t[1] - h[1] * t[0];
    const double dot = (0.0 + h[0] * t[0]) + h[1] * t[1];
    const int valid = sqrt((0.0 + t[0] * t[0]) + t[1] * t[1]) >= MIN_TARGET_NORM;
    out[i] = (weight * (valid ? -fabs(atan2(cross, dot)) : 0.0)) * scale;
  }
  release(b, 3);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(clearance_doc,
"clearance(foot_z, terrain_z, ref_contacts, out, rise_m, margin_m, weight, scale)\n\n"
"weight * r_c * scale of n rows into out (n,): foot_z, ref_contacts (n, 4), terrain_z (n, 4, s) float64.");

static PyObject* clearance(PyObject* self, PyObject* args) {
  Py_buffer b[4];
  double rise_m, margin_m, weight, scale;
  if (!PyArg_ParseTuple(args, "y*y*y*w*dddd", &b[0], &b[1], &b[2], &b[3], &rise_m, &margin_m,
                        &weight, &scale))
    return NULL;
  const Py_ssize_t n = rows_of(&b[3]);
  const Py_ssize_t s = n ? b[1].len / (Py_ssize_t)sizeof(double) / (n * NUM_LEGS) : 1;
  if (s < 1 || !check_doubles(&b[0], NUM_LEGS * n, "foot_z")
      || !check_doubles(&b[1], NUM_LEGS * n * s, "terrain_z")
      || !check_doubles(&b[2], NUM_LEGS * n, "ref_contacts")) {
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "terrain_z: no samples");
    release(b, 4);
    return NULL;
  }
  const double *z = b[0].buf, *terrain = b[1].buf, *ref = b[2].buf;
  double* out = b[3].buf;
  for (Py_ssize_t i = 0; i < n; i++) {
    double bonus[NUM_LEGS];
    for (int leg = 0; leg < NUM_LEGS; leg++, z++, ref++, terrain += s) {
      double top = terrain[0];
      for (Py_ssize_t j = 1; j < s; j++) top = np_maximum(top, terrain[j]);
      const int rise = (top - terrain[0]) >= rise_m;
      double above = (*z - top) / margin_m;
      above = np_clip(above, 0.0, 1.0);
      bonus[leg] = (*ref < 0.0 && rise) ? above : 0.0;
    }
    out[i] = (weight * (reduce_sum(bonus, NUM_LEGS) / NUM_LEGS)) * scale;
  }
  release(b, 4);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(joint_limit_doc,
"joint_limit(joint_pos, low, high, out, soft_margin_rad, weight, scale)\n\n"
"weight * r_q * scale of n rows into out (n,): -sum_j max(lo_j + m - q_j, q_j - hi_j + m, 0) of (n, k)\n"
"joint_pos and (k,) bounds, float64 (k <= 16).");

static PyObject* joint_limit(PyObject* self, PyObject* args) {
  Py_buffer b[4];
  double margin, weight, scale;
  if (!PyArg_ParseTuple(args, "y*y*y*w*ddd", &b[0], &b[1], &b[2], &b[3], &margin, &weight,
                        &scale))
    return NULL;
  const Py_ssize_t n = rows_of(&b[3]);
  const Py_ssize_t k = b[1].len / (Py_ssize_t)sizeof(double);
  if (k > 16 || !check_doubles(&b[0], k * n, "joint_pos") || !check_doubles(&b[2], k, "high")) {
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "at most 16 joints");
    release(b, 4);
    return NULL;
  }
  const double *q = b[0].buf, *low = b[1].buf, *high = b[2].buf;
  double* out = b[3].buf;
  double excess[16];
  for (Py_ssize_t i = 0; i < n; i++, q += k) {
    for (Py_ssize_t j = 0; j < k; j++)
      excess[j] = np_maximum(np_maximum((low[j] + margin) - q[j], (q[j] - high[j]) + margin),
                             0.0);
    out[i] = (weight * -reduce_sum(excess, k)) * scale;
  }
  release(b, 4);
  Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"velocity", velocity, METH_VARARGS, velocity_doc},
    {"stability", stability, METH_VARARGS, stability_doc},
    {"contact", contact, METH_VARARGS, contact_doc},
    {"energy", energy, METH_VARARGS, energy_doc},
    {"heading", heading, METH_VARARGS, heading_doc},
    {"clearance", clearance, METH_VARARGS, clearance_doc},
    {"joint_limit", joint_limit, METH_VARARGS, joint_limit_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_rewards",
    "The reward terms' arithmetic over n rows (loco_suite.tasks.rewards).", -1, methods,
};

PyMODINIT_FUNC PyInit__rewards(void) { return PyModule_Create(&module); }
