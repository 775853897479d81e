"""Bounded fuzz: random tasks, commands, noise and hostile actions never break an episode."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import loco_suite
from loco_suite.tasks.commands import MAX_SPEED_MPS, Command

TASKS = ("flat_trot", "flat_pace", "stairs_trot", "heightfield_trot", "hurdles_trot")
HOSTILE = st.sampled_from([np.nan, np.inf, -np.inf, 1e6, -1e6, 0.0, 0.3])


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    task=st.sampled_from(TASKS),
    frequency_hz=st.floats(0.5, 4.0),
    speed_mps=st.floats(0.0, MAX_SPEED_MPS),
    noise_scale=st.floats(0.0, 25.0),
    seed=st.integers(0, 2**31 - 1),
    hostile=st.lists(HOSTILE, min_size=12, max_size=12),
)
def test_random_tasks_and_hostile_actions_stay_finite(task, frequency_hz, speed_mps,
                                                      noise_scale, seed, hostile):
    env = loco_suite.load("a1", task, seed=seed, noise_scale=noise_scale,
                          command=Command(frequency_hz, speed_mps))
    spec = env.observation_spec()
    rng = np.random.default_rng(seed)
    timestep = env.reset()
    for step in range(25):
        action = np.array(hostile) if step % 5 == 0 else rng.uniform(-2, 2, 12)
        timestep = env.step(action)
        assert np.isfinite(timestep.reward)
        for key, value in timestep.observation.items():
            assert value.shape == spec[key].shape
            assert np.isfinite(value).all(), key
        if timestep.last():
            timestep = env.reset()
