"""Wrappers: Gymnasium (`gym_env`, needs the `gym` extra) and the multi-process `BatchedEnv`."""
