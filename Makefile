# The two commands of the README. Each one installs what it needs first (scripts/setup.sh).
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/paper

.PHONY: setup mission test lab figures clean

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

lab: setup
	$(BIN)/jupyter lab notebooks/

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
