"""The recipes of the shipped policies (`agents/pretrained/trot`, `trot_rear`), `fast`, and
`trot_rear_dr` (`trot_rear` continued under randomised dynamics).

Every stage trains `curriculum_trot` with the `fast` PPO preset, 48-step rollouts and rsl-rl's
Beta action distribution. Stage numbers follow the training history: stages 11, 14 and 16
were tried and not kept (docs/training.md).
"""

from __future__ import annotations

import copy

from agents.recipes import Average, Recipe, Stage, frozen

SHARED_TRAINING = {"task": "curriculum_trot", "preset": "fast", "num_steps_per_env": 48,
                   "distribution": "beta", "seed": 0}
"""`TrainConfig` fields of every stage."""

FOUR_TERRAINS = ["platforms", "stairs", "hurdles", "heightfield"]
AUTHORS_STEERING_S = 0.025
"""The authors' one-step steering law, which stages 1-13 trained with."""
SUITE_STEERING_S = 0.5
"""The suite's default steering time constant (loco_suite.tasks.commands)."""
MIRROR_LOSS = {"mirror_loss_coef": 5.0}
HALF_PPO_STEP = {"desired_kl": 0.005}


def merged(base: dict, changes: dict) -> dict:
    """`base` with `changes` applied, nested dicts merged key by key (neither is modified)."""
    result = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(result.get(key), dict):
            result[key] = merged(result[key], value)
        else:
            result[key] = copy.deepcopy(value)
    return result


COMMANDS = {"frequency_range_hz": [1.5, 3.0], "speed_range_mps": [0.4, 1.0],
            "steering_time_constant_s": AUTHORS_STEERING_S}
FOUR_THROWS = {"thrown_objects": {"trigger_time_s": [4.0, 10.0, 16.0, 22.0]}}
STAGE1 = merged(COMMANDS, {"reward": {"overshoot_penalty": 1.0, "c_alpha": 2.0}})
STAGE2 = merged(STAGE1, {**FOUR_THROWS, "curriculum": {"terrains": FOUR_TERRAINS,
                                                       "levels_m": [0.02, 0.05, 0.07, 0.09]}})
STAGE3 = merged(STAGE2, {"reward": {"c_alpha": 16.0}})
STAGE4 = merged(COMMANDS, {
    **FOUR_THROWS, "initial_yaw_range_rad": 0.5,
    "terrain_configs": {"heightfield": {"elevation_m": 0.12}},
    "reward": {"overshoot_penalty": 1.0, "c_alpha": 16.0, "w_heading": 0.5},
    "curriculum": {"terrains": FOUR_TERRAINS, "levels_m": [0.02, 0.05, 0.07, 0.09, 0.11],
                   "per_terrain": True, "terrain_weights": [1.0, 2.0, 1.0, 1.0],
                   "demote_window": 20, "demote_below": 0.25}})
STAGE5 = merged(STAGE4, {"curriculum": {"obstacles_to_cross": 2}})
STAGE6 = merged(STAGE4, {"curriculum": {"obstacles_to_cross": [2, 2, 4, 2]}})
STAGE8 = merged(STAGE6, {"reward": {"w_clearance": 1.5}})
STAGE9 = merged(STAGE8, {"rear_heightmap": True})
STAGE10 = merged(STAGE9, {"curriculum": {"terrain_weights": [1.0, 2.0, 2.0, 2.0]}})
STAGE12 = merged(STAGE10, {"rear_heightmap": "body"})
STAGE15 = merged(STAGE12, {"steering_time_constant_s": SUITE_STEERING_S})
STAGE17 = merged(STAGE15, {"thrown_objects": {
    "trigger_time_s": [2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0, 22.5, 25.0]}})
RANDOMIZATION = {
    "friction_scale": [0.5, 1.5], "trunk_added_mass_kg": [-1.0, 3.0],
    "trunk_com_offset_m": 0.03, "link_mass_scale": [0.8, 1.2], "motor_strength_scale": [0.8, 1.0],
    "kp_scale": [0.8, 1.2], "kd_scale": [0.8, 1.2], "joint_friction_loss_nm": [0.0, 0.3],
    "armature_scale": [1.0, 2.0], "imu_bias_rad": 0.05, "gyro_bias_radps": 0.2,
    "heightmap_offset_m": 0.02, "heightmap_drift_mps": 0.005, "heightmap_hole_fraction": 0.05,
    "heightmap_outlier_fraction": 0.05, "observation_latency_steps": [0, 20],
    "action_latency_steps": [0, 20]}
"""Every `Randomization` option over the range whose edges the `dynamics` experiment runs."""
STAGE18 = merged(STAGE17, {"randomization": RANDOMIZATION, "actuator": {}})
IN_PAINTED_HOLES = {"heightmap_hole_fraction": 0.0}
"""No holes in training: in-painted (as `loco_suite.deploy`'s controller fills them) on mostly
smooth terrain they are close to none; the `dynamics` experiment still runs them."""
JOINT_MARGIN = {"actions": {"joint_limit_margin_rad": 0.01}}
STAGE18B = merged(STAGE18, {"randomization": IN_PAINTED_HOLES, **JOINT_MARGIN})
JOINT_RANGE_KEPT = {"actions": {"joint_limit_margin_rad": 0.05},
                    "reward": {"w_joint_limit": 30.0, "joint_limit_soft_margin_rad": 0.05}}
"""PD targets 0.05 rad inside the ranges (a loaded knee overshoots its target by ~0.035 rad on
stairs) and a penalty on joints past that bound."""
STAGE19 = merged(STAGE18B, {**JOINT_RANGE_KEPT,
                            "curriculum": {"terrain_weights": [1.0, 3.0, 3.0, 1.0]}})
STIFF_KNEES = {"kp_nm_per_rad": [100.0, 100.0, 200.0]}
STAGE20 = merged(STAGE19, STIFF_KNEES)
"""Stage 19 with the knees' Kp at 200 N m/rad: the thigh's push through a loaded foot then
bends a knee half as far past its target, inside the 0.05 rad bound."""
STAGE21 = merged(STAGE20, {"curriculum": {"demote_below": 0.1,
                                            "terrain_weights": [1.0, 6.0, 3.0, 1.0]}})
"""Stage 20 with the stairs drawn 6x and demoted only below 10 % crossings: stage 20's stairs
level fell back to 2-7 cm after each few failures at 9 cm, so the 9 cm stairs were seldom met."""
STAGE21B = merged(STAGE20, {"randomization": {"nominal_fraction": 0.5}})
"""Stage 20 with half the episodes nominal: under every randomisation the stairs' level stays
at 5-7 cm (stage 21), so the 9 cm stairs are met in the nominal half."""
STAGE22 = merged(STAGE21B, {"reward": {"w_joint_limit": 60.0}})
"""Stage 21B with the joint-range penalty twice as heavy: the knees at 200 N m/rad leave room
to keep the joints inside their ranges without stopping the climb (w 150 did at 100)."""
STAGE23 = merged(STAGE22, {"actions": {"joint_limit_margin_rad": 0.08}})
"""Stage 22 with PD targets 0.08 rad inside the ranges: at w 60 a loaded rear knee still bent
~0.07 rad past a target at the 0.05 rad bound, up to 0.018 rad past its extended stop."""
FAST_A = merged(STAGE1, {"steering_time_constant_s": SUITE_STEERING_S,
                         "rear_heightmap": "body"})


def _stage(name: str, iterations: int, task_kwargs: dict, summary: str, **options) -> Stage:
    frozen_options = {key: frozen(options[key]) for key in ("train_kwargs", "ppo")
                      if key in options}
    return Stage(name, iterations, frozen(task_kwargs), summary, **{**options, **frozen_options})


TROT_REAR_STAGES = (
    _stage("stage1", 851, STAGE1, "the paper's curriculum (platforms and stairs of 2/5/7 cm), "
           "a wide under-speed kernel (c_alpha 2), an overshoot penalty"),
    _stage("stage2", 1576, STAGE2, "all four terrains up to 9 cm, a 3 kg cube thrown at 4, "
           "10, 16 and 22 s"),
    _stage("stage3", 2776, STAGE3, "the paper's under-speed kernel (c_alpha 16)"),
    _stage("stage4", 3351, STAGE4, "a curriculum level per terrain up to 11 cm (stairs drawn "
           "twice as often, demotion), a heading penalty, a random start yaw"),
    _stage("stage5", 4051, STAGE5, "a crossing counts past the first two obstacles"),
    _stage("stage6", 5351, STAGE6, "past the first four hurdles", selection="held_out"),
    _stage("stage7", 7001, STAGE6, "rsl-rl's left-right mirror loss (weight 5)",
           train_kwargs=MIRROR_LOSS, selection="held_out"),
    _stage("stage8", 7251, STAGE8, "a swing-foot clearance bonus before rises "
           "(w_clearance 1.5); shipped as agents/pretrained/trot", train_kwargs=MIRROR_LOSS,
           selection="held_out"),
    _stage("stage9", 8701, STAGE9, "the 8 x 8 rear heightmap, zero-weight inputs",
           train_kwargs=MIRROR_LOSS, widen="rear", selection="held_out"),
    _stage("stage10", 9001, STAGE10, "hurdles and the heightfield drawn as often as the "
           "stairs", train_kwargs=MIRROR_LOSS, selection="held_out"),
    _stage("stage12", 10001, STAGE12, "the rear grid carried under the trunk "
           "(rear_heightmap 'body', 14 x 8 rays)", train_kwargs=MIRROR_LOSS, widen="body",
           selection="held_out"),
    _stage("stage13", 11151, STAGE12, "half the PPO step (desired_kl 0.005), averaged",
           train_kwargs=MIRROR_LOSS, ppo=HALF_PPO_STEP, selection="average",
           average=Average(10775)),
    _stage("stage15", 11751, STAGE15, "the suite's 0.5 s steering time constant, averaged",
           train_kwargs=MIRROR_LOSS, ppo=HALF_PPO_STEP, selection="average",
           average=Average(11375)),
    _stage("stage17", 12951, STAGE17, "the cube thrown every 2.5 s, averaged; shipped as "
           "agents/pretrained/trot_rear", train_kwargs=MIRROR_LOSS, ppo=HALF_PPO_STEP,
           selection="average", average=Average(12575)),
)

TROT_REAR = Recipe(
    "trot_rear", "stage 8 plus a rear heightmap under the trunk, half the PPO step, the 0.5 s "
    "steering and frequent throws (17 PPO stages' worth, 39.79 M samples; all 18 targets)",
    TROT_REAR_STAGES, frozen(SHARED_TRAINING), ships="trot_rear")


def _then(stages: tuple[Stage, ...], name: str, description: str, stage: str, iterations: int,
          task_kwargs: dict, stage_summary: str, ships: str | None = None,
          continues: str = "trot_rear") -> Recipe:
    """`stages`, then one more continuing `trot_rear`'s at half its PPO step, with the mirror
    loss; `continues` names the shipped policy that `--from-shipped` starts from."""
    return Recipe(name, description, stages + (_stage(
        stage, iterations, task_kwargs, stage_summary, train_kwargs=MIRROR_LOSS,
        ppo=HALF_PPO_STEP),), frozen(SHARED_TRAINING), ships=ships, continues=continues)


TROT_REAR_DR = _then(
    TROT_REAR_STAGES, "trot_rear_dr", "trot_rear, then every randomisation, 0-20 ms latencies "
    "and the motor's torque-speed envelope (the dynamics experiment's ranges; 44.39 M samples; "
    "9 of 18 targets, not shipped: docs/experiments/2026-12-24-randomised-training.md)",
    "stage18", 14451, STAGE18, "randomised dynamics, sensors and latency, the motor envelope")
TROT_REAR_DR2 = _then(
    TROT_REAR_STAGES, "trot_rear_dr2", "trot_rear_dr's randomisation with the elevation map's "
    "holes in-painted and PD targets kept 0.01 rad inside the joint ranges (43.47 M samples; 16 "
    "of 18 targets, not shipped: docs/experiments/2026-12-24-in-painted-map-training.md)",
    "stage18", 14151, STAGE18B, "randomised dynamics, sensors and latency, the motor envelope; "
    "no raw holes; limit-aware targets")
TROT_REAR_DR3 = _then(
    TROT_REAR_DR2.stages, "trot_rear_dr3", "trot_rear_dr2, then PD targets 0.05 rad inside the "
    "joint ranges, a penalty on joints past them, and the stairs and hurdles drawn three times "
    "as often", "stage19", 15151, STAGE19, "targets 0.05 rad inside the joint ranges and a "
    "penalty past that (w 30); stairs and hurdles drawn 3x")
TROT_REAR_DR8 = _then(
    TROT_REAR_DR3.stages, "trot_rear_dr8", "trot_rear_dr3, then the knees' Kp at 200 N m/rad",
    "stage20", 15951, STAGE20, "the knees' Kp at 200 N m/rad")
TROT_REAR_DR9 = _then(
    TROT_REAR_DR8.stages, "trot_rear_dr9", "trot_rear_dr8, then the stairs drawn 6x and demoted "
    "only below 10 %", "stage21", 16351, STAGE21, "the stairs drawn 6x, demoted below 10 % "
    "crossings")
TROT_REAR_DR10 = _then(
    TROT_REAR_DR8.stages, "trot_rear_dr10", "trot_rear_dr8, then half the episodes nominal",
    "stage21", 16951, STAGE21B, "half the episodes nominal (randomization.nominal_fraction 0.5)")
TROT_REAR_DR11 = _then(
    TROT_REAR_DR10.stages, "trot_rear_dr11", "trot_rear_dr10, then the joint-range penalty at "
    "w 60 (53.92 M samples; all 18 targets and 3 of 4 sim-to-real bounds)", "stage22", 17551,
    STAGE22, "the joint-range penalty twice as heavy (w 60); shipped as "
    "agents/pretrained/trot_rear_dr11", ships="trot_rear_dr11")
TROT_REAR_DR12 = _then(
    TROT_REAR_DR11.stages, "trot_rear_dr12", "trot_rear_dr11, then PD targets 0.08 rad inside "
    "the joint ranges (55.15 M samples; all 18 targets and all 4 sim-to-real bounds)", "stage23",
    17951, STAGE23, "PD targets 0.08 rad inside the joint ranges", ships="trot_rear_dr12",
    continues="trot_rear_dr11")
TROT = TROT_REAR.until("stage8", "trot", "the paper's observation in eight stages (22.28 M "
                       "samples)", ships="trot")
HURDLES_3X = {"curriculum": {"terrain_weights": [1.0, 2.0, 3.0, 2.0]}}
"""The hurdles drawn three times as often as the platforms (stages 10-17: twice)."""
FAST = Recipe(
    "fast", "from a random policy: four throws, then the cube every 2.5 s, the hurdles drawn 3x "
    "(10.60 M samples, 2 h on 2 cores; 17 of 18 targets)",
    (_stage("stage_a", 851, FAST_A, "stage 1 with the under-body grid and the 0.5 s "
            "steering"),
     _stage("stage_b1", 2513, merged(STAGE15, HURDLES_3X), "stage 15's task (four throws), "
            "the hurdles drawn 3x, the mirror loss at the preset's PPO step",
            train_kwargs=MIRROR_LOSS),
     _stage("stage_b2", 3451, merged(STAGE17, HURDLES_3X), "stage 17's task (the cube every "
            "2.5 s), the hurdles drawn 3x, the mirror loss, averaged", train_kwargs=MIRROR_LOSS,
            selection="average", average=Average(3075))),
    frozen(SHARED_TRAINING))

RECIPES = {recipe.name: recipe for recipe in (TROT, TROT_REAR, FAST, TROT_REAR_DR,
                                              TROT_REAR_DR2, TROT_REAR_DR3, TROT_REAR_DR8,
                                              TROT_REAR_DR9, TROT_REAR_DR10, TROT_REAR_DR11,
                                              TROT_REAR_DR12)}
