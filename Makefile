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

# Two workers, each test file on one of them (its module fixtures built once): the suite's
# files ran side by side in two halves all along; serially it took 14 min at b0301c1. On
# their own after them: the schema fuzzing (under xdist schemathesis' parametrize yields one
# case instead of a test per operation) and the service's wall-clock checks (a budget kept
# to 10 %, the log lines of plans that must not run long enough to log progress), which a
# second worker's load would make a measure of the machine.
SERIAL := tests/app/test_limits_security.py tests/app/test_load_faults.py tests/app/test_service.py
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2 --dist loadfile $(addprefix --ignore=,$(SERIAL))
	$(BIN)/python -m pytest -q -p no:xdist $(SERIAL)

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
