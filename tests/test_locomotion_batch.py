"""`LocomotionBatch` against stepping each composer environment alone: the same MDP."""

from __future__ import annotations

import numpy as np
import pytest

import loco_suite
from loco_suite.tasks.commands import Command
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

ACTION_NOISE_RAD = 0.3  # per-step action noise that makes robots stumble, fall and reset


def _actions(rng: np.random.Generator, n: int, step: int) -> np.ndarray:
    """A rough gait-like action signal plus noise, so episodes differ and some robots fall."""
    phase = 2.0 * np.pi * 2.0 * step * 0.025
    base = 0.25 * np.sin(phase + np.arange(12))
    return base + ACTION_NOISE_RAD * rng.standard_normal((n, 12))


def _compare(task: str, steps: int, n: int = 3, env_kwargs: list[dict] | None = None,
             **kwargs) -> int:
    """Steps n envs alone and as a batch with the same actions; returns the resets seen.
    `env_kwargs[i]` adds to env i's `kwargs`."""
    env_kwargs = env_kwargs or [{}] * n
    alone = [loco_suite.load("a1", task, seed=10 + i, **kwargs, **env_kwargs[i])
             for i in range(n)]
    batch = LocomotionBatch([loco_suite.load("a1", task, seed=10 + i, **kwargs, **env_kwargs[i])
                             for i in range(n)])
    first = [env.reset().observation for env in alone]
    observed = tuple(alone[0].observation_spec())  # the batch's OBSERVATION_KEYS (+ rear)
    for key in observed:
        np.testing.assert_allclose(batch.observation[key], np.stack([o[key] for o in first]))
    rng = np.random.default_rng(0)
    resets = 0
    for step in range(steps):
        actions = _actions(rng, n, step)
        result = batch.step(actions)
        for i, env in enumerate(alone):
            timestep = env.step(actions[i])
            assert result.reward[i] == pytest.approx(timestep.reward, abs=1e-9), (step, i)
            assert result.discount[i] == timestep.discount
            assert bool(result.last[i]) == timestep.last(), (step, i)
            for name, value in env.task.reward_terms.items():
                assert result.reward_terms[name][i] == pytest.approx(value, abs=1e-9)
            np.testing.assert_allclose(result.ground_fraction[i], env.task.ground_fraction)
            assert result.speed_mps[i] == env.task.command.speed_mps
            for key in observed:
                np.testing.assert_allclose(result.observation[key][i], timestep.observation[key],
                                           rtol=0, atol=1e-9, err_msg=f"{key} step {step}")
            if timestep.last():
                resets += 1
                reset = env.reset().observation
                batch.reset(i)
                for key in observed:
                    np.testing.assert_allclose(batch.observation[key][i], reset[key])
    return resets


def _pace_changes(time_s, base_xy):
    """A command that changes every 0.3 s (frequency, speed, duty factor, gait): the
    look-ahead then sees changes ahead, as under the evaluation's obstacle schedule."""
    k = int(time_s / 0.3) % 3
    return Command(frequency_hz=(2.0, 3.0, 1.5)[k], speed_mps=(0.6, 0.8, 0.4)[k],
                   duty_factor=(0.5, 0.6, 0.5)[k], gait=("trot", "trot", "pace")[k])


def test_changing_commands_match_composer():
    """Commands that change within an episode reach the reference look-ahead at the same step
    as in the composer task (the batch once asked for the command one step too far ahead)."""
    from loco_suite.tasks.commands import ScheduledCommand

    _compare("flat_trot", steps=60, command=ScheduledCommand(_pace_changes))


def test_held_and_changing_commands_in_one_batch_match_composer():
    """A batch asks only its sources that are not `held` every step; sampled, constant and
    scheduled commands side by side still match their composer tasks."""
    from loco_suite.tasks.commands import ScheduledCommand

    _compare("flat_trot", steps=60, env_kwargs=[{}, {"command": Command(2.5, 0.7)},
                                                 {"command": ScheduledCommand(_pace_changes)}])


def test_the_authors_one_step_steering_matches_composer():
    """`steering_time_constant_s` reaches the batch's targets as the composer task's."""
    _compare("flat_trot", steps=60, steering_time_constant_s=0.025)


def test_flat_trot_matches_composer_with_noise_and_resets():
    assert _compare("flat_trot", 160, noise_scale=5.0) >= 2  # robots fall: resets covered


def test_curriculum_with_cubes_and_clearance_matches_composer():
    kwargs = {"reward": {"w_clearance": 1.5}, "command": Command(2.0, 0.6),
              "thrown_objects": {"trigger_time_s": (0.5, 1.5), "lateral_distance_m": 0.6}}
    assert _compare("curriculum_trot", 120, **kwargs) >= 2  # cubes fly at 0.5 and 1.5 s


def test_rear_heightmap_with_noise_cubes_and_resets_matches_composer():
    kwargs = {"rear_heightmap": True, "noise_scale": 3.0, "command": Command(2.0, 0.6),
              "thrown_objects": {"trigger_time_s": (0.5, 1.5), "lateral_distance_m": 0.6}}
    assert _compare("curriculum_trot", 120, **kwargs) >= 1
    _compare("hurdles_trot", 40, n=2, rear_heightmap=True, perception=False)
    _compare("hurdles_trot", 40, n=2, rear_heightmap="body", height=0.1)


def test_blind_stairs_match_composer():
    _compare("stairs_trot", 60, n=2, perception=False)


def test_mixed_configs_are_refused():
    envs = [loco_suite.load("a1", "flat_trot", seed=0),
            loco_suite.load("a1", "flat_trot", seed=1, noise_scale=2.0)]
    with pytest.raises(ValueError, match="effective_noise"):
        LocomotionBatch(envs)
    with pytest.raises(TypeError, match="Locomotion task"):
        LocomotionBatch([loco_suite.load("a1", "flat_stand", seed=0)])
    batch = LocomotionBatch(envs[:1])
    with pytest.raises(ValueError, match=r"shape \(1, 12\)"):
        batch.step(np.zeros(11))
    result = batch.step(np.full((1, 12), np.nan))  # sanitised, as composer's task does
    assert result.num_sanitised_actions[0] == 12 and np.isfinite(result.reward[0])


def test_a_diverged_sub_env_ends_alone_and_the_others_go_on(caplog):
    """A sub-env whose physics MuJoCo resets (a NaN state) ends with a warning, zero reward
    and discount; the others step as in a batch where nothing diverged; it resets cleanly."""
    def batch() -> LocomotionBatch:
        return LocomotionBatch([loco_suite.load("a1", "flat_trot", seed=i) for i in range(3)])

    hurt, calm = batch(), batch()
    actions = np.zeros((3, 12))
    hurt.step(actions)
    calm.step(actions)
    hurt.envs[1].physics.data.qpos[0] = np.nan
    result = hurt.step(actions)
    expected = calm.step(actions)
    assert result.diverged.tolist() == [False, True, False]
    assert result.last.tolist() == [False, True, False]
    assert result.reward[1] == 0.0 and result.discount[1] == 0.0
    assert all(values[1] == 0.0 for values in result.reward_terms.values())
    assert hurt.envs[1].task.diverged and "diverged" in caplog.text
    for key, values in result.observation.items():
        np.testing.assert_array_equal(values[[0, 2]], expected.observation[key][[0, 2]], key)
    np.testing.assert_array_equal(result.reward[[0, 2]], expected.reward[[0, 2]])
    hurt.reset(1)
    result = hurt.step(actions)
    assert not result.diverged.any() and not hurt.envs[1].task.diverged
    assert all(np.isfinite(values).all() for values in result.observation.values())


def test_a_sub_env_that_compiles_a_new_physics_at_reset_is_refused():
    env = loco_suite.load("a1", "flat_trot", seed=0)
    batch = LocomotionBatch([env])
    env._recompile_mjcf_every_episode = True  # composer's switch, off in LocoEnvironment
    with pytest.raises(RuntimeError, match="recompile_mjcf_every_episode"):
        batch.reset(0)


def test_batched_env_with_a_locomotion_batch_matches_stepping_alone():
    """BatchedEnv's LocomotionGroup: observation groups, rewards, dones and episode logs as
    stepping each env alone gives them; a task the batch cannot step falls back to that."""
    from agents import observation_groups as groups
    from loco_suite.wrappers.batched import BatchedEnv, TaskFactory

    factory = TaskFactory("a1", "flat_trot", {"noise_scale": 2.0})
    functions = {"observation_fn": groups.policy_and_privileged, "info_fn": groups.step_log}
    rng = np.random.default_rng(1)
    with BatchedEnv(factory, 3, seed=4, num_workers=0, **functions) as alone, \
            BatchedEnv(factory, 3, seed=4, num_workers=0, locomotion_batch=True,
                       **functions) as batched:
        logged = 0
        for step in range(120):
            actions = _actions(rng, 3, step)
            obs_a, rew_a, done_a, info_a = alone.step(actions)
            obs_b, rew_b, done_b, info_b = batched.step(actions)
            for group in obs_a:
                np.testing.assert_allclose(obs_b[group], obs_a[group], atol=1e-5)
            np.testing.assert_allclose(rew_b, rew_a, atol=1e-6)
            np.testing.assert_array_equal(done_b, done_a)
            np.testing.assert_array_equal(info_b["time_outs"], info_a["time_outs"])
            assert info_b["log"].keys() == info_a["log"].keys()
            for key, value in info_a["log"].items():
                assert info_b["log"][key] == pytest.approx(value, abs=1e-9), key
            logged += bool(info_a["log"])
        assert logged >= 2  # episodes ended and were logged
    with BatchedEnv(TaskFactory("a1", "flat_stand"), 2, num_workers=0,
                    locomotion_batch=True) as stand:  # not Locomotion: one by one
        _, rewards, _, _ = stand.step(np.zeros((2, 12)))
        assert rewards.shape == (2,)


def test_clearance_heights_of_the_batch_equal_each_arenas():
    """The batch's terrain heights for the clearance reward (box grounds at once, a
    heightfield by its arena) equal each arena's `terrain_height`, over new episodes of all
    four curriculum terrains and flat ground."""
    kwargs = {"reward": {"w_clearance": 1.5},
              "curriculum": {"terrains": ["platforms", "stairs", "hurdles", "heightfield"]}}
    envs = [loco_suite.load("a1", "curriculum_trot", seed=seed, **kwargs) for seed in range(6)]
    envs.append(loco_suite.load("a1", "flat_trot", seed=0, reward={"w_clearance": 1.5}))
    batch = LocomotionBatch(envs[:6])
    rng = np.random.default_rng(0)
    terrains = set()
    for _ in range(4):
        for i in range(6):
            batch.reset(i)
            terrains.add(envs[i].task.arena.current_terrain)
        points = np.stack([rng.uniform(-1.0, 14.0, (6, 4, 5)), rng.uniform(-2.5, 2.5, (6, 4, 5))],
                          axis=-1)
        expected = np.stack([env.task.arena.terrain_height(p[..., 0], p[..., 1])
                             for env, p in zip(envs[:6], points, strict=True)])
        np.testing.assert_array_equal(batch._step._terrain_heights(points), expected)
        assert np.any(expected > 0.0)
    assert terrains == {"platforms", "stairs", "hurdles", "heightfield"}
    flat = LocomotionBatch(envs[6:])
    np.testing.assert_array_equal(flat._step._terrain_heights(np.ones((1, 4, 5, 2))), 0.0)


def test_ended_sub_envs_step_but_their_task_hears_nothing(monkeypatch):
    """`step(actions, ended)`: an ended sub-env (next-step autoreset) is stepped with the
    others, but its task is told neither its base position (the curriculum's report reads the
    episode's last) nor asked to throw its cube."""
    kwargs = {"thrown_objects": {"trigger_time_s": [0.0]}}
    envs = [loco_suite.load("a1", "curriculum_trot", seed=i, **kwargs) for i in range(2)]
    batch = LocomotionBatch(envs)
    told, throws = [], []
    for index, env in enumerate(envs):
        monkeypatch.setattr(env.task, "note_base_position",
                            lambda pos, index=index: told.append(index))
        monkeypatch.setattr(env.task, "throw_if_due",
                            lambda physics, pos, index=index: throws.append(index))
    before = [env.physics.data.time for env in envs]
    batch.step(np.zeros((2, 12)), ended=np.array([True, False]))
    assert told == [1] and throws == [1]
    assert all(env.physics.data.time > t for env, t in zip(envs, before, strict=True))
