# Two entry points (see README): `make run` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test docs verification-report bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,dic,shapes]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/poromech run --out results/default --overwrite

# the suite in two processes, one per core of a 2-core machine: the verification tests in one,
# the unit and example tests in the other (the first's report follows the second's)
test: $(STAMP)
	@$(BIN)/python -m pytest -q -p no:cacheprovider tests/verification > .test-verification.log 2>&1 & pid=$$!; \
	$(BIN)/python -m pytest -q -p no:cacheprovider tests/unit tests/examples; other=$$?; \
	wait $$pid; verification=$$?; cat .test-verification.log; rm -f .test-verification.log; \
	test $$other -eq 0 && test $$verification -eq 0

docs: $(STAMP)  # the documentation site, warnings (broken links and references) as errors
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html

verification-report: $(STAMP)  # the verification page of the docs, from poromech verify's own output
	$(BIN)/poromech verify --out docs/verification --quiet

bench: $(STAMP)
	$(BIN)/python benchmarks/ceiling.py
	$(BIN)/python benchmarks/materials.py
	$(BIN)/python benchmarks/peridynamics.py
	$(BIN)/python benchmarks/dem.py
	$(BIN)/python benchmarks/lsdem.py
	$(BIN)/python benchmarks/mpm.py
	$(BIN)/python benchmarks/pd_coupled.py
	$(BIN)/python benchmarks/pd_drained_faces.py
	$(BIN)/python benchmarks/dem_fluid.py

clean:
	rm -rf $(VENV) results build docs/_build *.egg-info
