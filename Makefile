# Two commands set up a fresh machine (Python >= 3.11 with pip; see README.md and docs/INSTALL.md):
#   make reproduce   create .venv, install the package and regenerate the paper's figures in results/
#   make test        create .venv, build the wheel, install it with the test extras, run the suite
#                    and a smoke test of the installed wheel from outside the checkout (CI: .ci/run)
# Both create the virtual environment $(VENV) themselves (default .venv, git-ignored); activate it
# afterwards with `. .venv/bin/activate`. Both install the package from a freshly built wheel, never
# editable, so that a file missing from the wheel fails here as it would for a user.
PYTHON ?= python3
VENV ?= .venv
OUT ?= results
# torch first, pinned: a CPU build (on this project's machines it lies on disk); a bare `torch`
# requirement would fetch a multi-GB CUDA build, so no extra names torch.
TORCH ?= torch==2.13.0
# ray: the sweep and Ray tests (issue 15) run in CI too; fast: empty (numba is a core dependency),
# kept for old commands
TEST_EXTRAS ?= dev,train,viz,ray,export,optimize,fast

VPY := $(VENV)/bin/python
VPIP := $(VPY) -m pip
WHEEL_DIR := build/wheel
SMOKE := tests/smoke/wheel_smoke.py

.PHONY: venv wheel install install-dev develop test smoke reproduce lint bench clean

venv: $(VPY)

$(VPY):
	$(PYTHON) -m venv $(VENV) || { echo "error: '$(PYTHON) -m venv' failed; on Debian/Ubuntu install python3-venv" >&2; exit 1; }

# A fresh wheel every run (hatchling builds out of tree; only the wheel lands in $(WHEEL_DIR)).
wheel: $(VPY)
	rm -rf $(WHEEL_DIR)
	$(VPIP) wheel . --no-deps -w $(WHEEL_DIR)

# Uninstall first so that a stale installed copy never hides a file missing from the new wheel.
install: wheel
	$(VPIP) uninstall -y -q softjet-env
	$(VPIP) install "$$(ls $(WHEEL_DIR)/softjet_env-*.whl)[viz]"

install-dev: wheel
	$(VPIP) install $(TORCH)
	$(VPIP) uninstall -y -q softjet-env
	$(VPIP) install "$$(ls $(WHEEL_DIR)/softjet_env-*.whl)[$(TEST_EXTRAS)]"

# For working on the code: an editable install into the same venv (resources fall back to the
# checkout's assets/ and train/configs/). `make test` replaces it with the wheel again.
develop: $(VPY)
	$(VPIP) install $(TORCH)
	$(VPIP) install -e ".[$(TEST_EXTRAS)]"

# The venv's pytest executable (not `python -m pytest`), so that the checkout is not on sys.path and
# the tests import the installed package; SOFTJET_TEST_INSTALLED=1 makes tests/test_install.py check it.
# Two pytest-xdist workers (TEST_WORKERS), one per core; --dist loadgroup keeps the tests marked
# xdist_group together on one worker (the Ray tests share one local Ray runtime).
TEST_WORKERS ?= 2
test: install-dev
	SOFTJET_TEST_INSTALLED=1 MUJOCO_GL=egl $(VENV)/bin/pytest -q -p no:cacheprovider \
	  -n $(TEST_WORKERS) --dist loadgroup --durations=20
	$(MAKE) --no-print-directory smoke

# The installed wheel, used as a user would, from a temporary folder outside the checkout.
smoke:
	@tmp=$$(mktemp -d) && cp $(SMOKE) "$$tmp/" && cd "$$tmp" && \
	  SOFTJET_CHECKOUT="$(CURDIR)" MUJOCO_GL=egl "$(abspath $(VPY))" wheel_smoke.py && \
	  rm -rf "$$tmp"

reproduce: install
	MUJOCO_GL=egl $(VENV)/bin/softjet reproduce --out $(OUT)

lint:
	ruff check softjet_env tests eval train

bench:
	$(if $(wildcard $(VPY)),$(VPY),$(PYTHON)) eval/bench_step.py

clean:
	rm -rf build dist

# Mutation testing, outside CI (slow: many hours on two cores for every mutant). Runs mutmut 3
# over physics/, sim/ and envs/ ([tool.mutmut] in pyproject.toml) in a copy of this tree
# under $(MUTATION_DIR), so nothing is written into the repository, one module at a time in the
# order of MUTATION_MODULES; MUTATION_SAMPLE=N evaluates a seeded random sample of N mutants per
# module (MUTATION_SEED). The score goes to $(MUTATION_DIR)/score.json (per module and in total),
# the surviving mutants to $(MUTATION_DIR)/survivors.txt (docs/TESTING.md). MUTATION_KEEP=1 reuses
# the tree of an earlier run (its mutants and test-to-function map) instead of copying afresh;
# MUTATION_TOGETHER=1 runs all modules' mutants in one mutmut run (one clean-test pass).
MUTATION_DIR ?= /tmp/softjet-mutation
MUTATION_JOBS ?= 1
MUTATION_MODULES ?= physics.actuator physics.jet envs.tasks physics.geometry physics.hull physics.energy \
  physics.added_mass physics.motor physics.free_hull physics.lookup_tables physics.reference \
  sim.free_body sim.single sim.batched sim.mjcf sim.sweep \
  envs.core envs.config envs.tasks3d envs.softjet3d envs.randomization envs.gym_env envs.vector_env \
  envs.adapter envs.rendering
MUTATION_SAMPLE ?=
MUTATION_SEED ?= 0
MUTATION_KEEP ?=
MUTATION_TOGETHER ?=

.PHONY: mutation
mutation:
	@if [ -z "$(MUTATION_KEEP)" ] || [ ! -d "$(MUTATION_DIR)/tree" ]; then \
	  rm -rf "$(MUTATION_DIR)/tree" && mkdir -p "$(MUTATION_DIR)/tree" && \
	  git ls-files -co --exclude-standard | tar -cf - -T - | tar -xf - -C "$(MUTATION_DIR)/tree"; fi
	cd "$(MUTATION_DIR)/tree" && MUJOCO_GL=egl $(VPY) tests/mutation_driver.py run \
	  --modules $(MUTATION_MODULES) --jobs $(MUTATION_JOBS) --seed $(MUTATION_SEED) --out "$(MUTATION_DIR)" \
	  $(if $(MUTATION_SAMPLE),--sample $(MUTATION_SAMPLE)) $(if $(MUTATION_TOGETHER),--together)
