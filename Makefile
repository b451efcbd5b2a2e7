# Two entry points (see README): `make run` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test docs verification-report bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,dic,shapes,amg]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/poromech run --out results/default --overwrite

test: $(STAMP)  # two workers: grain-scale tests, docs and memory runs beside the continuum tests (tests/conftest.py)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup

docs: $(STAMP)  # the documentation site, warnings (broken links and references) as errors
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html

verification-report: $(STAMP)  # the verification page of the docs, from poromech verify's own output
	$(BIN)/poromech verify --out docs/verification --quiet

bench: $(STAMP)
	$(BIN)/python benchmarks/ceiling.py
	$(BIN)/python benchmarks/materials.py
	$(BIN)/python benchmarks/peridynamics.py
	$(BIN)/python benchmarks/newton.py
	$(BIN)/python benchmarks/bond_associated.py
	$(BIN)/python benchmarks/fracture.py
	$(BIN)/python benchmarks/dynamic_fracture.py
	$(BIN)/python benchmarks/desiccation.py
	$(BIN)/python benchmarks/dem.py
	$(BIN)/python benchmarks/lsdem.py
	$(BIN)/python benchmarks/mpm.py
	$(BIN)/python benchmarks/pd_coupled.py
	$(BIN)/python benchmarks/pd_drained_faces.py
	$(BIN)/python benchmarks/dem_fluid.py
	$(BIN)/python benchmarks/scaling.py

clean:
	rm -rf $(VENV) results build docs/_build *.egg-info
