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
$(VENV)/.package-installed: pyproject.toml setup.py $(CONSTRAINTS) $(wildcard loco_suite/*/*.c loco_suite/*/*.h) $(VENV)/.torch-installed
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

# Reproduces agents/pretrained/ from scratch: the heightmap dataset and encoder, the
# `trot_rear` recipe (agents/recipes/shipped.py; its first eight stages are `trot`), each
# policy's 20-seed evaluation and shipping. Resumable: run `make train` again after a kill.
# The stages and how they were found: docs/training.md.
TRAIN_DIR ?= runs/trot
# Task overrides merged into every stage, e.g. TASK_KWARGS='{"timing": {"physics_timestep_s": 0.0025}}'.
TASK_KWARGS ?=
RECIPE_ARGS = $(if $(TASK_KWARGS),--task-kwargs '$(TASK_KWARGS)',)

train: $(VENV)/.package-installed
	$(BIN)/python -m agents.heightmap_autoencoder --data data/heightmaps.npz
	$(MAKE) train-policy
	$(BIN)/python -m agents.evaluate all --policy $(TRAIN_DIR)/stage8 \
		--out $(TRAIN_DIR)/stage8/eval --seeds 20
	$(BIN)/python -m agents.ship $(TRAIN_DIR)/stage8 --out agents/pretrained/trot \
		--metrics $(TRAIN_DIR)/stage8/eval/metrics.json
	$(BIN)/python -m agents.evaluate all --policy $(TRAIN_DIR)/stage17_average \
		--out $(TRAIN_DIR)/stage17_average/eval --seeds 20
	$(BIN)/python -m agents.ship $(TRAIN_DIR)/stage17_average --out agents/pretrained/trot_rear \
		--metrics $(TRAIN_DIR)/stage17_average/eval/metrics.json

# The PPO stages alone (the encoder already trained: agents/pretrained/).
train-policy: $(VENV)/.package-installed
	$(BIN)/python -m agents.train --recipe trot_rear --log-dir $(TRAIN_DIR) $(RECIPE_ARGS)

# The `fast` recipe: trot_rear's final task from a random policy in two stages (2 h on 2
# cores), then its 20-seed evaluation (docs/training.md).
FAST_DIR ?= runs/fast
train-fast: $(VENV)/.package-installed
	$(BIN)/python -m agents.train --recipe fast --log-dir $(FAST_DIR) $(RECIPE_ARGS)
	$(BIN)/python -m agents.evaluate all --policy $(FAST_DIR)/stage_b2_average \
		--out $(FAST_DIR)/stage_b2_average/eval --seeds 20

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
