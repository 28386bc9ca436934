# The two commands of the README. Each one installs what it needs first (scripts/setup.sh).
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/paper

.PHONY: setup mission test test-latest lock lab gallery clean

setup:
	@bash scripts/setup.sh

# The main job: the paper's mission in MuJoCo (and on the ODE world), with its figures.
mission: setup
	$(BIN)/prts-verify mission prts_verify/problems/paper.toml --env mujoco --out $(OUT)/mujoco
	$(BIN)/prts-verify mission prts_verify/problems/paper.toml --env ode --out $(OUT)/ode

# The whole test suite: lint, layering contract, proofs_check, pytest (notebooks included), and
# beside it the float-sensitive modules again with numpy's SIMD paths switched off (scripts/suite.sh).
test: setup
	@bash scripts/suite.sh $(VENV)

# The same suite in a second environment built from pyproject.toml's ranges alone (no lock): the
# newest allowed versions. How a lock refresh is checked (docs/dependencies.md).
test-latest:
	@bash scripts/setup.sh --latest
	@bash scripts/suite.sh .venv-latest

# Refresh requirements/lock.txt and requirements/build.txt (LOCK_DATE=... pins PyPI's date).
lock:
	@bash scripts/lock.sh

# Redraw the README gallery from the logs of `make mission` (committed under docs/figures/).
gallery: setup
	$(BIN)/prts-verify figures --log $(OUT)/ode --out docs/figures/ode
	$(BIN)/prts-verify figures --log $(OUT)/mujoco --out docs/figures/mujoco --video
	cp $(OUT)/mujoco/fig2_terrain.png docs/figures/mujoco/

lab: setup
	$(BIN)/jupyter lab notebooks/

clean:
	rm -rf $(VENV) .venv-latest .venv-tools results .pytest_cache .hypothesis
