/* The policy observables of n worlds after a control step, written in one call.
 *
 * loco_suite.tasks.observation_buffers documents the observables and draws the noise (each
 * world's own generator); this kernel assembles them: the IMU (roll, pitch, body rates, plus
 * an episode's bias), the joint angles, the heightmaps, each plus its noise (std x draw), the
 * IMU and joint histories shifted, the base velocity and target rotated into the yaw frame
 * (libm's cos and sin), the foot contacts and the CPG reference. Rows not kept (diverged)
 * keep their values. Every operation is numpy's, in its order, with no fused multiply-adds.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#define NUM_BUFFERS 23
#define IMU_SIZE 5
#define NUM_LEGS 4

enum { KEEP, FRAME, BASE_VELOCITY, JOINTS, TARGET, TOUCH, HEIGHTS, REAR, BIAS, NOISE,
       STD_IMU, STD_MAP, STD_JOINTS, STD_REAR, REFERENCE, OUT_IMU, OUT_JOINTS, OUT_MAP, OUT_REAR,
       OUT_VELOCITY, OUT_CONTACTS, OUT_REFERENCE, OUT_TARGET };

static Py_ssize_t doubles(const Py_buffer* b) { return b->len / (Py_ssize_t)sizeof(double); }

/* Writes `count` readings of one row, each plus std x noise where the key has noise
 * (`offset` >= 0 into the row's draws), into `out`. */
static void noisy(const double* value, Py_ssize_t count, const double* std, Py_ssize_t stds,
                  const double* draws, Py_ssize_t offset, double* out) {
  for (Py_ssize_t j = 0; j < count; j++)
    out[j] = offset < 0 ? value[j] : value[j] + std[stds == 1 ? 0 : j] * draws[offset + j];
}

/* A history of `steps` rows of `width` (newest last): shift by one, then append `value`. */
static void append(double* history, Py_ssize_t steps, Py_ssize_t width, const double* value) {
  memmove(history, history + width, (size_t)((steps - 1) * width) * sizeof(double));
  memcpy(history + (steps - 1) * width, value, (size_t)width * sizeof(double));
}

PyDoc_STRVAR(write_doc,
"write(keep, frame, base_velocity, joints, target, touch, heights, rear, bias, noise,\n"
"      std_imu, std_map, std_joints, std_rear, reference, imu, joint_history, heightmap,\n"
"      rear_heightmap, velocity, contacts, reference_out, target_out, offsets,\n"
"      every_reference, contact_force_n) -> None\n\n"
"The observables of n worlds. keep: bool (n,), the rows written; frame (n, 8)\n"
"(orientation.body_frame); base_velocity (n, >= 6): linear (world), then angular (body);\n"
"joints (n, 12); target (n, 2) world xy;\n"
"touch (n, 4) N; heights, rear (n, R), (n, R') (rear and bias empty when unused); bias (n, 5);\n"
"noise (n, S) draws at offsets (imu, heightmap, joints, rear; -1 without noise); each std\n"
"(1,) or per entry; reference (n, H, 4). Outputs: the IMU and joint histories (n, h, 5),\n"
"(n, h, 12), the heightmaps, velocity (n, 3), contacts (n, 4), reference (n, H, 4) (every row\n"
"with every_reference, else the kept rows), target (n, 2). float64, C-contiguous.");

static PyObject* write_rows(PyObject* self, PyObject* args) {
  Py_buffer b[NUM_BUFFERS];
  Py_ssize_t offsets[4];
  int every_reference;
  double force_n;
  if (!PyArg_ParseTuple(args,
                        "y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*w*w*w*w*w*w*w*w*(nnnn)pd",
                        &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7], &b[8], &b[9],
                        &b[10], &b[11], &b[12], &b[13], &b[14], &b[15], &b[16], &b[17], &b[18],
                        &b[19], &b[20], &b[21], &b[22], &offsets[0], &offsets[1], &offsets[2],
                        &offsets[3], &every_reference, &force_n))
    return NULL;
  const Py_ssize_t n = b[KEEP].len;
  const Py_ssize_t rays = n ? doubles(&b[HEIGHTS]) / n : 0;
  const Py_ssize_t rear_rays = n ? doubles(&b[REAR]) / n : 0;
  const Py_ssize_t draws = n ? doubles(&b[NOISE]) / n : 0;
  const Py_ssize_t imu_steps = n ? doubles(&b[OUT_IMU]) / (n * IMU_SIZE) : 0;
  const Py_ssize_t joints = n ? doubles(&b[JOINTS]) / n : 0;
  const Py_ssize_t joint_steps = n && joints ? doubles(&b[OUT_JOINTS]) / (n * joints) : 0;
  const Py_ssize_t reference = n ? doubles(&b[REFERENCE]) / n : 0;
  const Py_ssize_t nv = n ? doubles(&b[BASE_VELOCITY]) / n : 0;
  const int biased = doubles(&b[BIAS]) > 0;
  int ok = n > 0 && joints > 0 && joints <= 64 && imu_steps >= 1 && joint_steps >= 1
           && doubles(&b[FRAME]) == 8 * n && nv >= 6 && doubles(&b[BASE_VELOCITY]) == nv * n
           && doubles(&b[TARGET]) == 2 * n
           && doubles(&b[TOUCH]) == NUM_LEGS * n && (!biased || doubles(&b[BIAS]) == 5 * n)
           && doubles(&b[OUT_MAP]) == rays * n && doubles(&b[OUT_REAR]) == rear_rays * n
           && doubles(&b[OUT_VELOCITY]) == 3 * n && doubles(&b[OUT_CONTACTS]) == NUM_LEGS * n
           && doubles(&b[OUT_REFERENCE]) == reference * n && doubles(&b[OUT_TARGET]) == 2 * n
           && doubles(&b[OUT_IMU]) == imu_steps * IMU_SIZE * n
           && doubles(&b[OUT_JOINTS]) == joint_steps * joints * n;
  if (!ok) {
    if (n > 0) PyErr_SetString(PyExc_ValueError, "observation buffers of mismatched shapes");
  } else {
    const unsigned char* keep = b[KEEP].buf;
    const double *frame = b[FRAME].buf, *q = b[JOINTS].buf, *target = b[TARGET].buf, *touch = b[TOUCH].buf,
                 *heights = b[HEIGHTS].buf, *rear = b[REAR].buf, *bias = b[BIAS].buf,
                 *noise = b[NOISE].buf, *ref = b[REFERENCE].buf;
    const double* std[4] = {b[STD_IMU].buf, b[STD_MAP].buf, b[STD_JOINTS].buf, b[STD_REAR].buf};
    const Py_ssize_t stds[4] = {doubles(&b[STD_IMU]), doubles(&b[STD_MAP]),
                                doubles(&b[STD_JOINTS]), doubles(&b[STD_REAR])};
    double *imu_out = b[OUT_IMU].buf, *joints_out = b[OUT_JOINTS].buf, *map = b[OUT_MAP].buf,
           *rear_out = b[OUT_REAR].buf, *velocity = b[OUT_VELOCITY].buf,
           *contacts = b[OUT_CONTACTS].buf, *ref_out = b[OUT_REFERENCE].buf,
           *target_out = b[OUT_TARGET].buf;
    for (Py_ssize_t i = 0; i < n; i++) {
      if (every_reference || keep[i])
        memcpy(ref_out + i * reference, ref + i * reference, (size_t)reference * sizeof(double));
      if (!keep[i]) continue;
      const double* row_noise = noise + i * draws;
      const double* f = frame + 8 * i;
      const double *lin = (const double*)b[BASE_VELOCITY].buf + nv * i, *ang = lin + 3;
      double imu[IMU_SIZE] = {f[0], f[1], ang[0], ang[1], ang[2]};
      if (biased)
        for (int j = 0; j < IMU_SIZE; j++) imu[j] = imu[j] + bias[IMU_SIZE * i + j];
      double value[64];
      noisy(imu, IMU_SIZE, std[0], stds[0], row_noise, offsets[0], value);
      append(imu_out + i * imu_steps * IMU_SIZE, imu_steps, IMU_SIZE, value);
      noisy(q + i * joints, joints, std[2], stds[2], row_noise, offsets[2], value);
      append(joints_out + i * joint_steps * joints, joint_steps, joints, value);
      noisy(heights + i * rays, rays, std[1], stds[1], row_noise, offsets[1], map + i * rays);
      if (rear_rays)
        noisy(rear + i * rear_rays, rear_rays, std[3], stds[3], row_noise, offsets[3],
              rear_out + i * rear_rays);
      const double yaw = f[2], c = cos(yaw), s = sin(yaw);
      const double vx = lin[0], vy = lin[1], tx = target[2 * i], ty = target[2 * i + 1];
      velocity[3 * i] = c * vx + s * vy;
      velocity[3 * i + 1] = c * vy - s * vx;
      velocity[3 * i + 2] = lin[2];
      target_out[2 * i] = c * tx + s * ty;
      target_out[2 * i + 1] = c * ty - s * tx;
      for (int leg = 0; leg < NUM_LEGS; leg++)
        contacts[NUM_LEGS * i + leg] = touch[NUM_LEGS * i + leg] > force_n ? 1.0 : -1.0;
    }
  }
  for (int i = 0; i < NUM_BUFFERS; i++) PyBuffer_Release(&b[i]);
  if (!ok) return n > 0 ? NULL : Py_NewRef(Py_None);
  Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"write", write_rows, METH_VARARGS, write_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_observations",
    "The policy observables of n worlds, written in one call "
    "(loco_suite.tasks.observation_buffers).", -1, methods,
};

PyMODINIT_FUNC PyInit__observations(void) { return PyModule_Create(&module); }
