# leidensweep -- every target installs what it needs into .venv first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LS := $(BIN)/leidensweep

# A dataset is recomputed when its config or the package changed.
PKG := $(wildcard leidensweep/*.py leidensweep/*/*.py leidensweep/data/*.json)
FIGS := fig2b fig2c fig3 crossover figS3 figS2 cylinder figS4
DROP_DATA := data/drop_phase.nc data/deposition.nc data/deposition_ablation.nc data/drop_phase_dynamic.nc
## The ringing worked sphere: one impact at 0.3 m/s from 1 mm, and six bounces from 3 mm and
## 15 mm on a hot plate and on a cold one (no evaporation): five one-process runs, two at a time.
RING := drop --elasticity dynamic --rtol 1e-3 --quiet
BOUNCES := $(RING) --bounces 6 --t-end 30
RING_DATA := data/impact.nc $(foreach p,hot cold,$(foreach h,3mm 15mm,data/bounces_$(p)_$(h).nc))
## The slow deposition of the worked sphere on a string (from 0.3 mm at 1 mm/s, 50 N/m), run to 1.5 s.
DEPOSITION := drop --height 300e-6 --string-speed 1e-3 --string-stiffness 50 --t-end 1.5 --settle-tol 0
FEM_DATA := data/fig2b_fem.nc data/fig2b_neohookean.nc data/fig2c_fem.nc data/fig3_fem.nc
DATA := $(FIGS:%=data/%.nc)

.PHONY: install lock example test test-all bench figures figure-inputs clean

## PIN=1 (the default) installs the tested versions of constraints.txt; PIN=0 the newest
## that pyproject.toml allows.
PIN ?= 1
CONSTRAINTS := $(if $(filter 1,$(PIN)),-c constraints.txt,)

## Byte-compiled once, here: where PYTHONDONTWRITEBYTECODE is set, as on the machines this was
## measured on, nothing else writes .pyc files, and every test subprocess and pool worker would
## compile its imports anew (clean-clone pytest 137 -> 165 s without them).  pip compiles what
## it installs one file at a time and the packages' own test suites with it (32 of the
## install's 44 s); compileall on every core, without the never-imported tests/ folders, does
## the same job in 11 s.  pip does not compile the editable package itself.
$(STAMP): pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile $(CONSTRAINTS) -e '.[test]'
	$(BIN)/python -m compileall -q -j0 -x '/tests?/' $(VENV)/lib leidensweep
	touch $(STAMP)

install: $(STAMP)

## constraints.txt anew: a fresh unpinned install in a scratch venv, frozen (then run make test).
lock:
	rm -rf .venv-lock && $(PY) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet --upgrade pip
	.venv-lock/bin/python -m pip install --quiet -e '.[test]'
	{ sed -n '1,3p' constraints.txt; .venv-lock/bin/python -m pip freeze --exclude-editable; } > constraints.new
	mv constraints.new constraints.txt && rm -rf .venv-lock

## The paper's worked example: R = 7 mm, E = 50 kPa, Table S2 materials.
example: $(STAMP)
	$(LS) solve --R 7e-3 --E 50e3

## The unit tests, on two processes (pytest-xdist; docs/times.md: what it takes on 2 cores);
## test-all adds the slow convergence studies and every slow documented command.
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m "slow or not slow"

data/%.nc: configs/%.toml $(PKG) $(STAMP)
	$(LS) run $< -o $@ --overwrite

results/figS4_fit.md: data/figS4.nc
	@echo "figS4 is a zip grid of three spheres: no exponents to fit" > $@

results/%_fit.md: data/%.nc
	$(LS) fit $< -o results > /dev/null

## Every figure of the paper into figures/, exponent tables and experiment design into results/.
data/deposition.nc: $(PKG) $(STAMP)
	$(LS) $(DEPOSITION) --save $@ --overwrite > /dev/null

data/deposition_ablation.nc: $(PKG) $(STAMP)
	$(LS) $(DEPOSITION) --ablation --save $@ --overwrite > /dev/null

data/impact.nc: $(PKG) $(STAMP)
	$(LS) $(RING) --velocity 0.3 --save $@ --overwrite > /dev/null
data/bounces_hot_%.nc: $(PKG) $(STAMP)
	$(LS) $(BOUNCES) --height $(subst mm,e-3,$*) --save $@ --overwrite > /dev/null
data/bounces_cold_%.nc: $(PKG) $(STAMP)
	$(LS) $(BOUNCES) --no-evaporation --height $(subst mm,e-3,$*) --save $@ --overwrite > /dev/null
## The datasets and tables behind the figures: independent targets, two at a time (the
## sweeps' pools share the two cores; the one-process drops and the fits fill the idle one;
## the longest, the finite spheres' sweeps and the ringing drops, start first).
FIGURE_INPUTS := $(FEM_DATA) $(RING_DATA) $(DATA) $(DROP_DATA) $(FIGS:%=results/%_fit.md) results/power.md
figure-inputs: $(FIGURE_INPUTS)
figures: $(STAMP)
	$(MAKE) --no-print-directory -j2 figure-inputs
	$(LS) figures --data data -o figures
	$(BIN)/python scripts/docs_tables.py
	@echo "figures/ and results/ are up to date"

results/power.md: data/figS2.nc
	$(LS) power $< -o results --figdir figures

## Slow convergence studies (pytest -m slow), the benchmarks (docs/benchmarks*.md) and the
## README's times from a clean clone (docs/times.md; run it on a quiet machine).
bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow || test $$? -eq 5
	$(BIN)/python scripts/bench_solver.py
	$(BIN)/python scripts/bench_models.py
	$(BIN)/python scripts/bench_sweep.py
	$(BIN)/python scripts/bench_threads.py
	$(BIN)/python scripts/bench_fem.py
	$(BIN)/python scripts/bench_lu.py
	$(BIN)/python scripts/finite_size_map.py
	$(BIN)/python scripts/lateral_map.py
	$(BIN)/python scripts/neohookean_map.py
	$(BIN)/python scripts/bench_neohookean.py
	$(BIN)/python scripts/neohookean_pareto.py
	$(BIN)/python scripts/accuracy_table.py
	$(BIN)/python scripts/bench_infer.py
	$(BIN)/python scripts/bench_drop.py
	$(BIN)/python scripts/stability_map.py
	$(BIN)/python scripts/readme_times.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
