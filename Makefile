# Two commands set up a fresh machine (see README.md):
#   make reproduce   install and regenerate the paper's figures and the performance profile
#   make test        install everything the tests need and run them
PYTHON ?= python3
PIP := $(PYTHON) -m pip
OUT ?= results

.PHONY: install install-dev test reproduce lint bench

install:
	$(PIP) install -e ".[viz]"

# torch first, pinned: it is a CPU build on this machine's disk; a bare `torch` would fetch CUDA.
install-dev:
	$(PIP) install torch==2.13.0
	$(PIP) install -e ".[dev,train,viz]"

test: install-dev
	MUJOCO_GL=egl $(PYTHON) -m pytest -q

reproduce: install
	MUJOCO_GL=egl $(PYTHON) -m softjet_env reproduce --out $(OUT)

lint:
	ruff check softjet_env tests eval train

bench:
	$(PYTHON) eval/bench_step.py
