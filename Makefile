# evogait: every target builds .venv from environment.lock when it is missing.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PROFILE ?= smoke
SEEDS ?= 0
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: help setup test test-all reproduce bench lint format clean-venv

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-10s %s\n", $$1, $$2}'

$(STAMP): environment.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

setup: $(STAMP) ## create .venv from environment.lock

test: $(STAMP) ## what CI runs: fast unit tests, every notebook under nbval, a smoke reproduce and checks of its store
	$(PY) -m pytest -m "not slow" -q -n auto
	@store=$$(mktemp -d) && trap 'rm -rf "$$store"' EXIT && \
	  echo "notebooks under nbval, store $$store" && \
	  EVOGAIT_RESULTS=$$store $(PY) -m pytest --nbval-lax -q -p no:cacheprovider notebooks/ && \
	  echo "make reproduce PROFILE=smoke into $$store/smoke" && \
	  $(PY) -m evogait reproduce --profile smoke --results "$$store/smoke" && \
	  EVOGAIT_SMOKE_STORE=$$store/smoke $(PY) -m pytest -q -p no:cacheprovider tests/test_smoke_store.py

test-all: $(STAMP) ## every test, the slow ones included
	$(PY) -m pytest -q -n auto

reproduce: $(STAMP) ## the study: PROFILE=smoke|quick|paper SEEDS="0 1 2" ONLY="g2-flat ..." WORKERS=n
	$(PY) -m evogait reproduce --profile $(PROFILE) --seeds $(SEEDS) $(if $(ONLY),--only $(ONLY)) $(if $(WORKERS),--workers $(WORKERS))

bench: $(STAMP) ## print speed ratios measured side by side
	$(PY) benchmarks/bench.py

lint: $(STAMP) ## ruff check, format check, and mypy on evogait/
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

format: $(STAMP) ## apply ruff's formatting and safe fixes
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

clean-venv: ## remove .venv
	rm -rf $(VENV)
