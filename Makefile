# The two set-up commands (see README): `make demo` and `make test`.
# Each creates .venv when missing (CPU torch first, then the package), and is idempotent.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
CONSTRAINTS := constraints.txt
EXTRAS := gym,train,dev

.PHONY: demo test test-floors lint pytest benchmark train train-policy train-fast constraints clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(VENV)/.torch-installed: | $(BIN)/python
	$(BIN)/pip install --quiet torch==2.13.0
	touch $@

# constraints.txt pins every library to the versions the shipped numbers were measured with
# (contact-rich episodes are chaotic: another MuJoCo release moves 20-seed success rates).
$(VENV)/.package-installed: pyproject.toml setup.py $(CONSTRAINTS) loco_suite/walkers/_fan_rays.c loco_suite/walkers/ray_math.h loco_suite/_data_rows.c $(VENV)/.torch-installed
	$(BIN)/pip install --quiet -c $(CONSTRAINTS) -e ".[$(EXTRAS)]"
	touch $@

demo: $(VENV)/.package-installed
	$(BIN)/python -m agents.demo

lint: $(VENV)/.package-installed
	$(BIN)/ruff check loco_suite agents benchmarks tests

pytest: $(VENV)/.package-installed
	$(BIN)/python -m pytest

test: lint pytest

benchmark: $(VENV)/.package-installed
	$(BIN)/python -m benchmarks.throughput
	$(BIN)/python -m benchmarks.composer_floor
	$(BIN)/python -m benchmarks.env_phases
	$(BIN)/python -m benchmarks.throughput --policy agents/pretrained/trot
	$(BIN)/python -m benchmarks.throughput --policy agents/pretrained/trot --batch 32 --steps 3200
	$(BIN)/python -m benchmarks.batched
	$(BIN)/python -m benchmarks.gym_vector
	$(BIN)/python -m benchmarks.ppo --torch-threads 1 2
	$(BIN)/python -m benchmarks.mirror_loss

# Reproduces agents/pretrained/ from scratch: heightmap dataset and encoder, PPO on the
# curriculum in eight stages and three more for the rear-heightmap policy (each resumable: run
# `make train` again after a kill; each stage continues the last checkpoint of the one before,
# optimiser and curriculum level included),
# evaluation and shipping. All stages: the `fast` preset, rsl-rl's Beta action distribution
# scaled to the +-0.5 rad clip, 48-step rollouts, commands 1.5-3.0 Hz / 0.4-1.0 m/s and an
# overshoot penalty in the velocity reward (README, "Deviations").
# Stage 1: the paper's curriculum (platforms and stairs of 2/5/7 cm), a wide under-speed
#   kernel (c_alpha 2).
# Stage 2: all four terrains up to 9 cm, a 3 kg cube thrown at the robot at 4, 10, 16, 22 s.
# Stage 3: as stage 2 with the paper's under-speed kernel (c_alpha 16).
# Stage 4: as stage 3 with a curriculum level per terrain (2/5/7/9/11 cm; stairs drawn twice
#   as often; a level drops after 20 attempts with under 25 % crossed), heightfield cells up
#   to 12 cm, a heading penalty (w_heading 0.5) and a random start yaw of +-0.5 rad.
# Stage 5: as stage 4, an episode counts as a crossing only past the first two obstacles.
# Stage 6: as stage 5, past the first four hurdles (still two platforms, two stairs flights,
#   the heightfield's one patch).
# Stage 7: as stage 6 with rsl-rl's left-right mirror loss (agents.symmetry, weight 5).
# Stage 8: as stage 7 with a swing-foot clearance bonus before rises (reward w_clearance 1.5,
#   not in the paper), from stage 7's last checkpoint; shipped at its 250th iteration, the
#   one chosen on held-out seeds (agents.select).
# Stage 9: as stage 8 with the rear heightmap (rear_heightmap: 8 x 8 rays under the rear
#   feet; not in the paper, its Sec. VI future work), from stage 8's last checkpoint widened
#   with zero-weight inputs for the 64 readings (agents.widen), a fresh Adam state.
# Stage 10: as stage 9 with hurdles and the heightfield drawn as often as the stairs, from
#   stage 9's last checkpoint (Adam kept); shipped in session 26 at the iteration chosen on
#   held-out seeds (agents.select --rank targets).
# Stage 12 (agents/pretrained/trot_rear, beside stage 8's policy; session 27's stage 11 was not
#   shipped): as stage 10 with the rear grid carried forward under the trunk (rear_heightmap
#   "body", 14 x 8 rays; not in the paper), from stage 10's last checkpoint widened with
#   zero-weight inputs for the 48 new cells (agents.widen --rear-grid body), a fresh Adam
#   state; shipped at the iteration chosen on held-out seeds (agents.select --rank targets).
# Stage 13 (agents/pretrained/trot_rear since session 29): as stage 12 at half its PPO step
#   (desired_kl 0.005 for the adaptive learning rate), from stage 12's shipped checkpoint with
#   a fresh Adam state; shipped as the weight average of its checkpoints from
#   STAGE13_AVERAGE_FIRST to the last, every 25 iterations (agents.average).
TRAIN_DIR ?= runs/trot
# PHYSICS_TIMESTEP_S=0.0025 trains every stage at 2.5 ms physics (10 substeps; evaluation
# stays at 1 ms), e.g. `make train-policy PHYSICS_TIMESTEP_S=0.0025 TRAIN_DIR=runs/fast`.
PHYSICS_TIMESTEP_S ?=
COMMA := ,
TIMING_KWARGS = $(if $(PHYSICS_TIMESTEP_S),$(COMMA) "timing": {"physics_timestep_s": $(PHYSICS_TIMESTEP_S)})
STAGE1_ITERATIONS ?= 851
STAGE2_ITERATIONS ?= 1576
STAGE3_ITERATIONS ?= 2776
STAGE4_ITERATIONS ?= 3351
STAGE5_ITERATIONS ?= 4051
STAGE6_ITERATIONS ?= 5351
STAGE7_ITERATIONS ?= 7001
STAGE8_ITERATIONS ?= 7251
STAGE9_ITERATIONS ?= 8701
STAGE10_ITERATIONS ?= 9001
STAGE12_ITERATIONS ?= 10001
STAGE13_ITERATIONS ?= 11151
STAGE13_AVERAGE_FIRST ?= 10775
STAGE15_ITERATIONS ?= 11751
STAGE15_AVERAGE_FIRST ?= 11375
STAGE17_ITERATIONS ?= 12951
STAGE17_AVERAGE_FIRST ?= 12575
TRAIN_ARGS = --task curriculum_trot --preset fast --steps-per-env 48 --distribution beta
# Stages 1-13 steered back to the line y = 0 with the authors' one-step law (0.025 s, one
# control step); stage 15 with the suite's default since session 31, 0.5 s
# (loco_suite.tasks.commands.STEERING_TIME_CONSTANT_S).
AUTHORS_STEERING = "steering_time_constant_s": 0.025
SUITE_STEERING = "steering_time_constant_s": 0.5
COMMANDS_KWARGS = "frequency_range_hz": [1.5, 3.0], "speed_range_mps": [0.4, 1.0], \
	$(AUTHORS_STEERING)$(TIMING_KWARGS)
FOUR_TERRAINS = "terrains": ["platforms", "stairs", "hurdles", "heightfield"]
THROWN_KWARGS = "thrown_objects": {"trigger_time_s": [4.0, 10.0, 16.0, 22.0]}
TERRAIN_KWARGS = $(THROWN_KWARGS), \
	"curriculum": {$(FOUR_TERRAINS), "levels_m": [0.02, 0.05, 0.07, 0.09]}
STAGE1_KWARGS = {$(COMMANDS_KWARGS), "reward": {"overshoot_penalty": 1.0, "c_alpha": 2.0}}
STAGE2_KWARGS = {$(COMMANDS_KWARGS), "reward": {"overshoot_penalty": 1.0, "c_alpha": 2.0}, \
	$(TERRAIN_KWARGS)}
STAGE3_KWARGS = {$(COMMANDS_KWARGS), "reward": {"overshoot_penalty": 1.0, "c_alpha": 16.0}, \
	$(TERRAIN_KWARGS)}
# Stages 4-8 share everything but the curriculum's crossing count and stage 8's reward term.
LATE_STAGE_REWARD = "overshoot_penalty": 1.0, "c_alpha": 16.0, "w_heading": 0.5
LATE_STAGE_COMMON = $(COMMANDS_KWARGS), $(THROWN_KWARGS), "initial_yaw_range_rad": 0.5, \
	"terrain_configs": {"heightfield": {"elevation_m": 0.12}}
LATE_STAGE_KWARGS = $(LATE_STAGE_COMMON), "reward": {$(LATE_STAGE_REWARD)}
CURRICULUM_LEVELS = $(FOUR_TERRAINS), "levels_m": [0.02, 0.05, 0.07, 0.09, 0.11], \
	"per_terrain": true
CURRICULUM_DEMOTION = "demote_window": 20, "demote_below": 0.25
PER_TERRAIN_CURRICULUM = $(CURRICULUM_LEVELS), "terrain_weights": [1.0, 2.0, 1.0, 1.0], \
	$(CURRICULUM_DEMOTION)
STAGE4_KWARGS = {$(LATE_STAGE_KWARGS), "curriculum": {$(PER_TERRAIN_CURRICULUM)}}
STAGE5_KWARGS = {$(LATE_STAGE_KWARGS), \
	"curriculum": {$(PER_TERRAIN_CURRICULUM), "obstacles_to_cross": 2}}
WHOLE_COURSE = "obstacles_to_cross": [2, 2, 4, 2]
WHOLE_COURSE_CURRICULUM = "curriculum": {$(PER_TERRAIN_CURRICULUM), $(WHOLE_COURSE)}
STAGE6_KWARGS = {$(LATE_STAGE_KWARGS), $(WHOLE_COURSE_CURRICULUM)}
CLEARANCE_REWARD = "reward": {$(LATE_STAGE_REWARD), "w_clearance": 1.5}
STAGE8_BODY = $(LATE_STAGE_COMMON), $(CLEARANCE_REWARD), $(WHOLE_COURSE_CURRICULUM)
STAGE8_KWARGS = {$(STAGE8_BODY)}
STAGE9_KWARGS = {$(STAGE8_BODY), "rear_heightmap": true}
# Stage 10: stage 9 with hurdles and the heightfield drawn as often as the stairs.
STAGE10_CURRICULUM = "curriculum": {$(CURRICULUM_LEVELS), \
	"terrain_weights": [1.0, 2.0, 2.0, 2.0], $(CURRICULUM_DEMOTION), $(WHOLE_COURSE)}
STAGE10_KWARGS = {$(LATE_STAGE_COMMON), $(CLEARANCE_REWARD), $(STAGE10_CURRICULUM), \
	"rear_heightmap": true}
STAGE12_KWARGS = {$(LATE_STAGE_COMMON), $(CLEARANCE_REWARD), $(STAGE10_CURRICULUM), \
	"rear_heightmap": "body"}
STAGE13_PPO = --ppo '{"desired_kl": 0.005}'
STAGE13_LAST = $(shell echo $$(($(STAGE13_ITERATIONS) - 1)))
# Stage 15 (agents/pretrained/trot_rear since session 31): stage 13's average trained on under
# the suite's 0.5 s steering, at stage 13's PPO step, shipped as its last 16 checkpoints' average.
STAGE15_KWARGS = $(subst $(AUTHORS_STEERING),$(SUITE_STEERING),$(STAGE12_KWARGS))
STAGE15_LAST = $(shell echo $$(($(STAGE15_ITERATIONS) - 1)))
# Stage 17 (agents/pretrained/trot_rear since session 41; docs/experiments/
# session41_harder_throws.md, its "stage 17b"): stage 15's average with the cube thrown every
# 2.5 s (ten triggers, not four), shipped as its last 16 checkpoints' average.
FREQUENT_THROWS = "thrown_objects": {"trigger_time_s": [2.5, 5.0, 7.5, 10.0, 12.5, 15.0, \
	17.5, 20.0, 22.5, 25.0]}
STAGE17_KWARGS = $(subst $(THROWN_KWARGS),$(FREQUENT_THROWS),$(STAGE15_KWARGS))
STAGE17_LAST = $(shell echo $$(($(STAGE17_ITERATIONS) - 1)))
# $(call stage,DIR,ITERATIONS,KWARGS,PREVIOUS_DIR,PREVIOUS_ITERATIONS[,EXTRA_ARGS]): train one
# stage, seeded (once) with the previous stage's last checkpoint and its summary (budget so far).
define stage
	mkdir -p $(1)
	test -n "$$(ls $(1)/model_*.pt 2>/dev/null)" || \
		cp $(4)/model_$(shell echo $$(($(5) - 1))).pt $(4)/summary.json $(1)/
	$(call resume_stage,$(1),$(2),$(3),$(6))
endef
# $(call widened_stage,DIR,ITERATIONS,KWARGS,PREVIOUS_DIR,PREVIOUS_ITERATIONS,EXTRA_ARGS
# [,WIDEN_ARGS]): as `stage`, seeded with the previous stage's last checkpoint widened for the
# rear heightmap's inputs (agents.widen; WIDEN_ARGS e.g. `--rear-grid body`).
define widened_stage
	mkdir -p $(1)
	test -n "$$(ls $(1)/model_*.pt 2>/dev/null)" || { \
		$(BIN)/python -m agents.widen $(4)/model_$(shell echo $$(($(5) - 1))).pt \
			$(1)/model_$(shell echo $$(($(5) - 1))).pt $(7) && cp $(4)/summary.json $(1)/; }
	$(call resume_stage,$(1),$(2),$(3),$(6))
endef
# $(call resume_stage,DIR,ITERATIONS,KWARGS[,EXTRA_ARGS]): train DIR on from its checkpoint.
define resume_stage
$(BIN)/python -m agents.train $(TRAIN_ARGS) --iterations $(2) --log-dir $(1) \
		--task-kwargs '$(3)' --resume $(4)
endef
train: $(VENV)/.package-installed
	$(BIN)/python -m agents.heightmap_autoencoder --data data/heightmaps.npz
	$(MAKE) train-policy
	$(BIN)/python -m agents.evaluate all --policy $(TRAIN_DIR)_stage8 \
		--out $(TRAIN_DIR)_stage8/eval --seeds 20
	$(BIN)/python -m agents.ship $(TRAIN_DIR)_stage8 --out agents/pretrained/trot \
		--metrics $(TRAIN_DIR)_stage8/eval/metrics.json
	$(BIN)/python -m agents.evaluate all --policy $(TRAIN_DIR)_stage17_average \
		--out $(TRAIN_DIR)_stage17_average/eval --seeds 20
	$(BIN)/python -m agents.ship $(TRAIN_DIR)_stage17_average --out agents/pretrained/trot_rear \
		--metrics $(TRAIN_DIR)_stage17_average/eval/metrics.json

# The fourteen PPO stages alone and stages 13, 15 and 17's checkpoint averages, exported,
# with the encoder already trained (agents/pretrained/).
train-policy: $(VENV)/.package-installed
	$(BIN)/python -m agents.train $(TRAIN_ARGS) --iterations $(STAGE1_ITERATIONS) \
		--log-dir $(TRAIN_DIR)_stage1 --task-kwargs '$(STAGE1_KWARGS)' \
		$(if $(wildcard $(TRAIN_DIR)_stage1/model_*.pt),--resume,)
	$(call stage,$(TRAIN_DIR)_stage2,$(STAGE2_ITERATIONS),$(STAGE2_KWARGS),$(TRAIN_DIR)_stage1,$(STAGE1_ITERATIONS))
	$(call stage,$(TRAIN_DIR)_stage3,$(STAGE3_ITERATIONS),$(STAGE3_KWARGS),$(TRAIN_DIR)_stage2,$(STAGE2_ITERATIONS))
	$(call stage,$(TRAIN_DIR)_stage4,$(STAGE4_ITERATIONS),$(STAGE4_KWARGS),$(TRAIN_DIR)_stage3,$(STAGE3_ITERATIONS))
	$(call stage,$(TRAIN_DIR)_stage5,$(STAGE5_ITERATIONS),$(STAGE5_KWARGS),$(TRAIN_DIR)_stage4,$(STAGE4_ITERATIONS))
	$(call stage,$(TRAIN_DIR)_stage6,$(STAGE6_ITERATIONS),$(STAGE6_KWARGS),$(TRAIN_DIR)_stage5,$(STAGE5_ITERATIONS))
	$(call stage,$(TRAIN_DIR)_stage7,$(STAGE7_ITERATIONS),$(STAGE6_KWARGS),$(TRAIN_DIR)_stage6,$(STAGE6_ITERATIONS),--mirror-loss-coef 5.0)
	$(call stage,$(TRAIN_DIR)_stage8,$(STAGE8_ITERATIONS),$(STAGE8_KWARGS),$(TRAIN_DIR)_stage7,$(STAGE7_ITERATIONS),--mirror-loss-coef 5.0)
	$(call widened_stage,$(TRAIN_DIR)_stage9,$(STAGE9_ITERATIONS),$(STAGE9_KWARGS),$(TRAIN_DIR)_stage8,$(STAGE8_ITERATIONS),--mirror-loss-coef 5.0)
	$(call stage,$(TRAIN_DIR)_stage10,$(STAGE10_ITERATIONS),$(STAGE10_KWARGS),$(TRAIN_DIR)_stage9,$(STAGE9_ITERATIONS),--mirror-loss-coef 5.0)
	$(call widened_stage,$(TRAIN_DIR)_stage12,$(STAGE12_ITERATIONS),$(STAGE12_KWARGS),$(TRAIN_DIR)_stage10,$(STAGE10_ITERATIONS),--mirror-loss-coef 5.0,--rear-grid body)
	$(call stage,$(TRAIN_DIR)_stage13,$(STAGE13_ITERATIONS),$(STAGE12_KWARGS),$(TRAIN_DIR)_stage12,$(STAGE12_ITERATIONS),--mirror-loss-coef 5.0 $(STAGE13_PPO))
	$(BIN)/python -m agents.average $(TRAIN_DIR)_stage13 --out $(TRAIN_DIR)_stage13_average \
		--checkpoints $(shell seq $(STAGE13_AVERAGE_FIRST) 25 $(STAGE13_LAST))
	$(call resume_stage,$(TRAIN_DIR)_stage13_average,$(STAGE13_ITERATIONS),$(STAGE12_KWARGS),--mirror-loss-coef 5.0 $(STAGE13_PPO))
	$(call stage,$(TRAIN_DIR)_stage15,$(STAGE15_ITERATIONS),$(STAGE15_KWARGS),$(TRAIN_DIR)_stage13_average,$(STAGE13_ITERATIONS),--mirror-loss-coef 5.0 $(STAGE13_PPO))
	$(BIN)/python -m agents.average $(TRAIN_DIR)_stage15 --out $(TRAIN_DIR)_stage15_average \
		--checkpoints $(shell seq $(STAGE15_AVERAGE_FIRST) 25 $(STAGE15_LAST))
	$(call resume_stage,$(TRAIN_DIR)_stage15_average,$(STAGE15_ITERATIONS),$(STAGE15_KWARGS),--mirror-loss-coef 5.0 $(STAGE13_PPO))
	$(call stage,$(TRAIN_DIR)_stage17,$(STAGE17_ITERATIONS),$(STAGE17_KWARGS),$(TRAIN_DIR)_stage15_average,$(STAGE15_ITERATIONS),--mirror-loss-coef 5.0 $(STAGE13_PPO))
	$(BIN)/python -m agents.average $(TRAIN_DIR)_stage17 --out $(TRAIN_DIR)_stage17_average \
		--checkpoints $(shell seq $(STAGE17_AVERAGE_FIRST) 25 $(STAGE17_LAST))
	$(call resume_stage,$(TRAIN_DIR)_stage17_average,$(STAGE17_ITERATIONS),$(STAGE17_KWARGS),--mirror-loss-coef 5.0 $(STAGE13_PPO))

# The compressed recipe (docs/experiments/session40_three_hours.md), from a random policy in
# two stages: (A) stage 1 with the under-body grid and the 0.5 s steering from the first
# step; (B) stage 15's task config with the mirror loss at rsl-rl's default PPO step, to
# FAST_ITERATIONS. 17.05 M samples, 3 h 00 min on this 2-core VM: 17 of the 18 targets (the
# same count as trot_rear's 10 h 3 min); not shipped.
FAST_A_KWARGS = $(subst $(AUTHORS_STEERING),$(SUITE_STEERING),{$(COMMANDS_KWARGS), \
	"rear_heightmap": "body", "reward": {"overshoot_penalty": 1.0, "c_alpha": 2.0}})
FAST_ITERATIONS ?= 5551
train-fast: $(VENV)/.package-installed
	$(BIN)/python -m agents.train $(TRAIN_ARGS) --iterations $(STAGE1_ITERATIONS) \
		--log-dir $(TRAIN_DIR)_fast_A --task-kwargs '$(FAST_A_KWARGS)' \
		$(if $(wildcard $(TRAIN_DIR)_fast_A/model_*.pt),--resume,)
	$(call stage,$(TRAIN_DIR)_fast_B,$(FAST_ITERATIONS),$(STAGE15_KWARGS),$(TRAIN_DIR)_fast_A,$(STAGE1_ITERATIONS),--mirror-loss-coef 5.0)
	$(BIN)/python -m agents.evaluate all --policy $(TRAIN_DIR)_fast_B \
		--out $(TRAIN_DIR)_fast_B/eval --seeds 20

# Rewrites constraints.txt from .venv (after a deliberate upgrade; re-measure the shipped
# policies' numbers with it, README "Reproducibility").
constraints: $(VENV)/.package-installed
	{ sed -n '1,3p' constraints.txt; $(BIN)/pip freeze --exclude-editable | sed 's/+cpu$$//'; } \
		> constraints.txt.new && mv constraints.txt.new constraints.txt

# The test suite at the oldest supported libraries (constraints-floors.txt, pyproject's floors):
# the same set-up in its own venv; not one of the two set-up commands (~8 min here).
FLOORS_VENV := .venv-floors
FLOORS := VENV=$(FLOORS_VENV) CONSTRAINTS=constraints-floors.txt

test-floors:
	$(MAKE) --no-print-directory $(FLOORS_VENV)/.package-installed $(FLOORS)
	$(FLOORS_VENV)/bin/pip freeze --exclude-editable | grep -iE '^(mujoco|dm.control|numpy|scipy|torch|rsl-rl-lib|onnxruntime)=='
	$(MAKE) --no-print-directory pytest $(FLOORS)

clean:
	rm -rf $(VENV) $(FLOORS_VENV) .pytest_cache .ruff_cache
