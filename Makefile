# The two set-up commands (see README): `make demo` and `make test`.
# Each creates .venv when missing (CPU torch first, then the package), and is idempotent.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
EXTRAS := gym,train,dev

.PHONY: demo test lint pytest benchmark train clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(VENV)/.torch-installed: | $(BIN)/python
	$(BIN)/pip install --quiet torch==2.13.0
	touch $@

$(VENV)/.package-installed: pyproject.toml $(VENV)/.torch-installed
	$(BIN)/pip install --quiet -e ".[$(EXTRAS)]"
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
	$(BIN)/python -m benchmarks.throughput --policy agents/pretrained/trot
	$(BIN)/python -m benchmarks.batched
	$(BIN)/python -m benchmarks.ppo --torch-threads 1 2

# Reproduces agents/pretrained/ from scratch: heightmap dataset and encoder, PPO on the
# curriculum (resumable: run it again after a kill), evaluation and shipping. One stage: the
# paper's curriculum and PPO (`fast` preset), rsl-rl's Beta action distribution scaled to the
# +-0.5 rad clip, 48-step rollouts, and the velocity reward with a wider under-speed kernel and
# an overshoot penalty (README, "Deviations").
TRAIN_DIR ?= runs/trot
TRAIN_ITERATIONS ?= 851
TRAIN_TASK_KWARGS = {"frequency_range_hz": [1.5, 3.0], "speed_range_mps": [0.4, 1.0], \
	"reward": {"overshoot_penalty": 1.0, "c_alpha": 2.0}}
train: $(VENV)/.package-installed
	$(BIN)/python -m agents.heightmap_autoencoder --data data/heightmaps.npz
	$(BIN)/python -m agents.train --task curriculum_trot --preset fast \
		--iterations $(TRAIN_ITERATIONS) --log-dir $(TRAIN_DIR) --steps-per-env 48 \
		--distribution beta --task-kwargs '$(TRAIN_TASK_KWARGS)' \
		$(if $(wildcard $(TRAIN_DIR)/model_*.pt),--resume,)
	$(BIN)/python -m agents.evaluate all --policy $(TRAIN_DIR) --out $(TRAIN_DIR)/eval --seeds 20
	$(BIN)/python -m agents.ship $(TRAIN_DIR) --out agents/pretrained/trot \
		--metrics $(TRAIN_DIR)/eval/metrics.json

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
