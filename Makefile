# The two commands of the README. Each one installs what it needs first (scripts/setup.sh).
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/paper

.PHONY: setup mission test lab gallery clean

setup:
	@bash scripts/setup.sh

# The main job: the paper's mission in MuJoCo (and on the ODE world), with its figures.
mission: setup
	$(BIN)/prts-verify mission prts_verify/problems/paper.toml --env mujoco --out $(OUT)/mujoco
	$(BIN)/prts-verify mission prts_verify/problems/paper.toml --env ode --out $(OUT)/ode

# The whole test suite: lint, layering contract, proofs_check, pytest (notebooks included).
test: setup
	$(BIN)/ruff check prts_verify proofs_check tests benchmarks
	$(BIN)/lint-imports
	$(BIN)/python -m proofs_check
	$(BIN)/python -m pytest

# Redraw the README gallery from the logs of `make mission` (committed under docs/figures/).
gallery: setup
	$(BIN)/prts-verify figures --log $(OUT)/ode --out docs/figures/ode
	$(BIN)/prts-verify figures --log $(OUT)/mujoco --out docs/figures/mujoco --video
	cp $(OUT)/mujoco/fig2_terrain.png docs/figures/mujoco/

lab: setup
	$(BIN)/jupyter lab notebooks/

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
