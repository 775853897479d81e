"""Wrappers: Gymnasium (`gym_env`, `gym_vector`, and `gym_registration`, whose import registers
the ids; they need the `gym` extra) and the multi-process `BatchedEnv`."""
