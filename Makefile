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
	@# the ecos host (ecospy) needs Debian's libtbb12: installed where it is missing and apt-get can
	@ldconfig -p | grep -q 'libtbb.so.12 ' || apt-get install -y -q libtbb12 >/dev/null 2>&1 || \
	  (apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libtbb12 >/dev/null 2>&1) || \
	  echo "note: libtbb12 not installed: the ecos host checks will be skipped"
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
