# The single source of truth for setting up, running and testing dcl-gcs; CI calls `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-fast lint typecheck pytest bench debian-tools node-tools clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	$(BIN)/pip install -q --no-deps 'MAVProxy>=1.8.70,<2'  # the receiving GCS of the --forward test; its GUI deps are not needed
	touch $(STAMP)

setup: $(STAMP)

## The main job: the service beside an emulated swarm, recording, the live page.
demo: $(STAMP)
	$(BIN)/dcl-gcs demo

## Debian's packages the tests run: chromium (browser tests; no browser download works here)
## prometheus (promtool checks /metrics) and nodejs + npm (the npm MCAP readers). One apt-get
## update, only for what is missing.
debian-tools:
	@missing=""; \
	[ -x /usr/bin/chromium ] || missing="$$missing chromium"; \
	command -v promtool >/dev/null || missing="$$missing prometheus"; \
	command -v npm >/dev/null || missing="$$missing nodejs npm"; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else echo "the tests need Debian's$$missing: sudo apt-get install$$missing"; fi; \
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
pytest: $(STAMP) debian-tools node-tools
	$(BIN)/python -m pytest $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

test: lint typecheck pytest

## The quick loop: no slow end-to-end tests.
test-fast: $(STAMP) node-tools
	$(BIN)/python -m pytest -m 'not slow' -q

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .ruff_cache
