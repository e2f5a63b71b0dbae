# Set-up is automatic: every target bootstraps .venv from pyproject.toml when it is missing or stale.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: serve test lint bench openapi report clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,eval]'
	touch $(STAMP)

serve: $(STAMP)
	$(BIN)/mmplan serve

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python -m bench.planner --out bench/results/planner.json

openapi: $(STAMP)
	$(BIN)/python -m app.openapi_export openapi/openapi.json

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info

report: $(STAMP)
	$(BIN)/python -m evaluation.report --out docs/report
