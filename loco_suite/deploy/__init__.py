"""Running a trained policy on a robot: the 40 Hz `Controller` (no MuJoCo), its `Reading`,
and `OnnxPolicy`. `loco_suite.deploy.sim_loop` drives the simulated A1 through the same
interface, with sensor and actuator latency."""

from loco_suite.deploy.controller import Controller, ControllerConfig, Reading
from loco_suite.deploy.onnx_policy import OnnxPolicy

__all__ = ["Controller", "ControllerConfig", "OnnxPolicy", "Reading"]
