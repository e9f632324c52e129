# suspension_ocp: the two commands of the README, and a few more.
#   make reproduce   create .venv, install, run the paper's study -> results/
#   make test        create .venv, install with test extras, run the tests
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PYTEST_WORKERS ?= 2
# worker processes of `make reproduce`; the files do not depend on it (tests/test_study.py)
REPRODUCE_JOBS ?= 2
# The problems here are small and dense: multithreaded BLAS only adds overhead
# (the LQR weight search ran 6x slower with it on two cores). Override to change.
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: reproduce test test-slow test-notebooks notebooks bench lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(VENV)/.installed-core: $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e .
	@touch $@

$(VENV)/.installed-test: $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e '.[test,notebooks]'
	@touch $@ $(VENV)/.installed-core

reproduce: $(VENV)/.installed-core
	$(VENV)/bin/suspension-ocp reproduce --out results --jobs $(REPRODUCE_JOBS)

test: $(VENV)/.installed-test
	$(PY) -m pytest -m "not slow and not notebooks" -n $(PYTEST_WORKERS) -q

# pytest exits 5 when a marker selects no test: that is not a failure here.
test-slow: $(VENV)/.installed-test
	$(PY) -m pytest -m "slow" -n $(PYTEST_WORKERS) -q || [ $$? -eq 5 ]

test-notebooks: $(VENV)/.installed-test
	$(PY) -m pytest -m notebooks -q || [ $$? -eq 5 ]

# JupyterLab on the notebooks (the `notebooks` extra).
notebooks: $(VENV)/.installed-test
	$(VENV)/bin/jupyter lab notebooks/

bench: $(VENV)/.installed-test
	$(PY) benchmarks/closed_loop.py
	$(PY) benchmarks/simulation.py
	$(PY) benchmarks/lqr_tuning.py
	$(PY) benchmarks/compile.py

lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check suspension_ocp tests benchmarks

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
