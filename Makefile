# leidensweep -- every target installs what it needs into .venv first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install example test bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## The paper's worked example: R = 7 mm, E = 50 kPa, Table S2 materials.
example: $(STAMP)
	$(BIN)/leidensweep solve --R 7e-3 --E 50e3

test: $(STAMP)
	$(BIN)/python -m pytest -q

## Slow convergence studies (pytest -m slow) and the solver benchmark.
bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	$(BIN)/python scripts/bench_solver.py
	$(BIN)/python scripts/bench_sweep.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
