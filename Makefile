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

.PHONY: help setup browser test test-all reproduce report bench lint format clean-venv

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-10s %s\n", $$1, $$2}'

$(STAMP): environment.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

setup: $(STAMP) ## create .venv from environment.lock

BROWSER_PACKAGES := chromium chromium-driver
browser: ## Debian's chromium and chromium-driver for the report's browser test, when missing
	@if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then exit 0; fi; \
	if [ "$$(id -u)" -eq 0 ]; then sudo=; \
	elif command -v sudo >/dev/null; then sudo=sudo; \
	else echo "error: the report's browser test needs Debian's packages $(BROWSER_PACKAGES);" \
	  "install them as root: apt-get install -y --no-install-recommends $(BROWSER_PACKAGES)" >&2; \
	  exit 1; fi; \
	echo "installing Debian's $(BROWSER_PACKAGES) for the report's browser test"; \
	$$sudo apt-get update -q && \
	$$sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
	  $(BROWSER_PACKAGES) || { echo "error: could not install $(BROWSER_PACKAGES)" >&2; exit 1; }

# after the unit tests: every notebook under nbval against an empty store, then a smoke
# reproduce into a temporary store and the checks of what it holds
define NOTEBOOKS_AND_SMOKE_STORE
	@store=$$(mktemp -d) && trap 'rm -rf "$$store"' EXIT && \
	  echo "notebooks under nbval, store $$store" && \
	  EVOGAIT_RESULTS=$$store $(PY) -m pytest --nbval-lax -q -p no:cacheprovider notebooks/ && \
	  echo "make reproduce PROFILE=smoke into $$store/smoke" && \
	  $(PY) -m evogait reproduce --profile smoke --results "$$store/smoke" && \
	  EVOGAIT_SMOKE_STORE=$$store/smoke $(PY) -m pytest -q -p no:cacheprovider tests/test_smoke_store.py
endef

test: $(STAMP) browser ## what CI runs: fast unit tests, every notebook under nbval, a smoke reproduce and checks of its store
	$(PY) -m pytest -m "not slow" -q -n auto
	$(NOTEBOOKS_AND_SMOKE_STORE)

test-all: $(STAMP) browser ## what make test runs, with the slow unit tests
	$(PY) -m pytest -q -n auto
	$(NOTEBOOKS_AND_SMOKE_STORE)

reproduce: $(STAMP) ## the study: PROFILE=smoke|quick|paper SEEDS="0 1 2" ONLY="g2-flat ..." WORKERS=n
	$(PY) -m evogait reproduce --profile $(PROFILE) --seeds $(SEEDS) $(if $(ONLY),--only $(ONLY)) $(if $(WORKERS),--workers $(WORKERS))

report: $(STAMP) ## render the store into a static HTML site under results/report/
	$(PY) -m evogait report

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
