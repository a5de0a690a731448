# Two entry points: `make demo` and `make test`. Both create .venv on first use.
# `make test` = ruff + the import contracts (lint-imports, pyproject.toml) + pytest.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= runs/demo-pick-and-place

.PHONY: demo test lint clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

# The main job on the built-in default UAM: the thesis pick-and-place (Table 4.4).
demo: $(STAMP)
	$(BIN)/uam model
	$(BIN)/uam run pick-and-place --out $(DEMO_OUT)
	@echo "run folder: $(DEMO_OUT)  (open $(DEMO_OUT)/replay.html in a browser)"

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) runs
