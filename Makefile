# Two commands do all the set-up on a fresh machine:
#   make demo   build the FMUs, run the paper's experiments, print the summary, write plots to out/
#   make test   run the test suite
# Each creates .venv from pyproject.toml on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test fmus curves bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

fmus: $(STAMP)
	$(PY) build_fmu.py

demo: $(STAMP)
	$(PY) -m harness demo

test: $(STAMP)
	$(PY) -m pytest -q

curves: $(STAMP)
	$(PY) -m harness curves

bench: $(STAMP)
	$(PY) -m harness bench-shape

clean:
	rm -rf dist out
