# uavrig: the two set-up commands are `make demo` and `make test` (each creates .venv on first use).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out/demo
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: demo test test-all lint venv clean controller-table

$(BIN)/python:
	@echo "make: creating $(VENV) and installing uavrig with its dependencies (about a minute, once; pip is quiet)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	@echo "make: installing uavrig and its dependencies into $(VENV) (pip install -e '.[dev,fast,envs,tune]')"
	$(BIN)/pip install --quiet -e '.[dev,fast,envs,tune]'
	touch $@

venv: $(VENV)/.installed

## demo: the main job with built-in defaults (scenario 3 with NMPC: metrics, plots and video in $(OUT))
demo: $(VENV)/.installed
	$(BIN)/uavrig demo --out $(OUT)

## test: the default test suite (slow tests deselected; `make test-all` runs them too)
test: $(VENV)/.installed
	$(BIN)/python -m pytest -q

test-all: $(VENV)/.installed
	$(BIN)/python -m pytest -q -m ''

## controller-table: regenerate the metric tables in docs/controllers.md
controller-table: $(VENV)/.installed
	$(BIN)/python tools/controller_table.py

lint: $(VENV)/.installed
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) out build dist *.egg-info
