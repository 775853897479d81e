"""Simulation glue: the dm_control environment, the control-step observation updater, physics
stepping and the batched reads and writes of MjData rows (`_data_rows`, compiled when possible).
"""
