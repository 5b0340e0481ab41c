# Two commands work on a fresh machine, set-up included:
#   make demo   the small benchmark: record data, train PrimeNet and baselines, evaluate, print the table
#   make test   the test suite (offline), against a plain non-editable `pip install .` of the project
SHELL := /bin/bash
# `python3.12` may be a pyenv shim that refuses to run; take the first interpreter that really is 3.12.
PY312 := $(shell for p in python3.12 $(wildcard $(HOME)/.pyenv/versions/3.12*/bin/python3.12) /usr/local/bin/python3.12 /usr/bin/python3.12; do $$p -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null && { echo $$p; break; }; done)
VENV := .venv
BIN := $(VENV)/bin
DEPS_STAMP := $(VENV)/.deps-installed
export HF_HUB_OFFLINE := 1

.PHONY: venv install test test-fast test-install docs-check demo demo-cli bench-small bench bench-mujoco bench-mujoco-stock bench-driving-small bench-driving-stock ablations ablations-mujoco clean-venv

$(DEPS_STAMP): pyproject.toml
	@test -n "$(PY312)" || { echo "No Python 3.12 interpreter found (lerobot>=0.5 needs 3.12)."; exit 1; }
	test -x $(BIN)/python || $(PY312) -m venv $(VENV)
	$(BIN)/pip install ".[train,experts,experts-jax,stock,driving,metaworld,test]"
	@# torchcodec cannot load without a system FFmpeg; LeRobot then falls back to PyAV with a long traceback.
	$(BIN)/pip uninstall -y -q torchcodec || true
	touch $(DEPS_STAMP)

venv: $(DEPS_STAMP)

# A plain (non-editable) install of the current tree, as a user would have it.
install: venv
	$(BIN)/pip install -q --no-deps --force-reinstall .

# One worker per core, at most 4: every worker starts lerobot-train / lerobot-eval subprocesses that load
# torch, so one per core on a many-core machine would multiply the memory the suite needs.
test: install
	PRIMENET_EXPECT_INSTALLED=1 $(BIN)/pytest -q -n auto --maxprocesses=4 -m "not install" tests

# The inner loop: everything but the subprocess runs of the CLIs and trainers (marked slow).
test-fast: install
	PRIMENET_EXPECT_INSTALLED=1 $(BIN)/pytest -q -n auto --maxprocesses=4 -m "not slow and not install" tests

# The install contract: each extra combination the README names in a fresh venv (uv, from its cache)
# runs every console script's --help and imports what its extras allow.
test-install: venv
	$(BIN)/pytest -q -n auto --maxprocesses=4 -m install tests/test_install.py

# Generated pages and tables are what their result files give (README, docs, verdicts, experts table).
docs-check: venv
	$(BIN)/python eval/update_readme.py --check=true
	$(BIN)/python eval/experts_table.py --check=true
	$(BIN)/python -m lerobot_primenet.bench.verdict --all=true --check=true

# The small benchmark (Hopper positions-only, 3 methods x 2 seeds) into a folder of its own, so that it
# really trains on a fresh clone (the committed results under eval/results/ would be skipped as done);
# resumable: a second `make demo` only prints the table.
demo: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_small.json --out=outputs/demo_bench_small

# The same idea through LeRobot's own CLI (lerobot-train / lerobot-eval), a few hundred steps.
demo-cli: install
	$(BIN)/python eval/demo.py

# Benchmarks (need the shipped experts): sweeps of task x method x seed, results under eval/results/.
bench-small: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_small.json

bench: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_full.json
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_driving.json
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_driving_small.json
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_driving_stock.json

bench-driving-small: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_driving_small.json

# Stock LeRobot ACT / Diffusion / VQ-BeT (ResNet-18 backbones) on the small driving benchmark's data and
# budget; its table borrows bench-driving-small's BC and PrimeNet rows.
bench-driving-stock: install bench-driving-small
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_driving_stock.json

bench-mujoco: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_mujoco.json

# Stock LeRobot ACT / Diffusion on the same benchmarks; its table borrows bench-mujoco's BC and PrimeNet rows.
bench-mujoco-stock: install bench-mujoco
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/bench_mujoco_stock.json

ablations: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/ablations.json

ablations-mujoco: install
	$(BIN)/python -m lerobot_primenet.bench.sweep --config=configs/ablations_mujoco.json

clean-venv:
	rm -rf $(VENV)
