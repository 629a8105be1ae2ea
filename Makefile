# The single source of truth for setting up, running and testing dcl-gcs; CI calls `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-fast lint typecheck pytest bench browser node-tools clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

## The main job: the service beside an emulated swarm, recording, the live page.
demo: $(STAMP)
	$(BIN)/dcl-gcs demo

## Debian's Chromium for the browser tests (no browser download works here).
browser:
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "browser tests need Debian's chromium: sudo apt-get install chromium"; fi; \
	fi

## npm readers the MCAP tests run (tests/js: @mcap/core, @foxglove/schemas), when node exists.
NODE_STAMP := tests/js/node_modules/.installed
$(NODE_STAMP): tests/js/package.json tests/js/package-lock.json
	cd tests/js && npm ci --no-audit --no-fund --loglevel=error && touch .installed-tmp && mv .installed-tmp node_modules/.installed

node-tools:
	@if command -v npm >/dev/null 2>&1; then $(MAKE) --no-print-directory $(NODE_STAMP); \
	else echo "MCAP reader tests need node and npm: sudo apt-get install nodejs npm"; fi

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy

## Every test, slow end-to-end ones included. pytest's exit 5 (no tests ran) is a failure.
pytest: $(STAMP) browser node-tools
	$(BIN)/python -m pytest $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

test: lint typecheck pytest

## The quick loop: no slow end-to-end tests.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m 'not slow' -q

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .ruff_cache
