# Quick start: `make demo` and `make test`. Both bootstrap .venv/ when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

LEAFLET_VERSION := 1.9.4
LEAFLET := gcs/web/static/vendor/leaflet/leaflet.js

.PHONY: demo test lint typecheck pytest bench clean vendor

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# torch 2.13.0 first: on this platform that is the CPU build; an unpinned torch pulls CUDA.
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The live map's library (docs/web.md): Leaflet from the npm registry at build time, pinned, not committed.
$(LEAFLET):
	npm install --no-save --no-audit --no-fund --prefix build/npm leaflet@$(LEAFLET_VERSION)
	rm -rf gcs/web/static/vendor/leaflet && mkdir -p gcs/web/static/vendor/leaflet
	cp -r build/npm/node_modules/leaflet/dist/leaflet.js build/npm/node_modules/leaflet/dist/leaflet.css \
		build/npm/node_modules/leaflet/dist/images build/npm/node_modules/leaflet/LICENSE gcs/web/static/vendor/leaflet/

vendor: $(LEAFLET)

demo: $(STAMP) $(LEAFLET)
	$(BIN)/sar-gcs demo

lint: $(STAMP)
	$(BIN)/ruff check .

typecheck: $(STAMP)
	$(BIN)/mypy planner gcs sitl_mocks

pytest: $(STAMP) $(LEAFLET)
	$(BIN)/pytest

test: lint typecheck pytest

bench: $(STAMP)
	$(BIN)/sar-gcs bench world

clean:
	rm -rf out .pytest_cache .mypy_cache .ruff_cache
