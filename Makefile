# Two commands do all the set-up on a fresh machine:
#   make demo   build the FMUs, run the paper's experiments, print the summary, write plots to out/
#   make test   run the test suite (on every core)
# Each creates .venv from pyproject.toml on first use and installs nothing outside it.
#   make native-hosts   (optional, as root) Debian's libtbb12 for the ecos host
#   make cross-tools    (optional, as root) wine and qemu-user, to run the Windows and ARM binaries in the tests
#   make docs   the documentation site, out/docs/html/index.html (Sphinx; the examples are executed)
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test fmus curves bench docs clean native-hosts cross-tools

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

fmus: $(STAMP)
	$(PY) build_fmu.py

demo: $(STAMP)
	$(PY) -m harness demo

# On every core (pytest-xdist); each build product is made once per run (tests/conftest.py). Modules with a
# costly module-scoped fixture keep their tests in one worker (xdist_group, conftest.py; --dist loadgroup).
test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist loadgroup

curves: $(STAMP)
	$(PY) -m harness curves

bench: $(STAMP)
	$(PY) -m harness bench-shape

# Warnings are errors: a broken cross-reference, an example that raises or a docstring that is not valid
# reST fails the build with its file and line. The FMUs are built first (the examples run them).
docs: $(STAMP)
	$(PY) build_fmu.py
	$(PY) -m sphinx -W --keep-going -b html docs out/docs/html
	@echo "the documentation: out/docs/html/index.html"

# The ecos host (ecospy) needs Debian's libtbb12, a system library: this target installs it (as root, with
# apt-get), nothing else does. Without it the ecos checks are skipped with a message.
native-hosts:
	@ldconfig -p | grep -q 'libtbb.so.12 ' && echo "libtbb12 is installed" || \
	  apt-get install -y -q libtbb12 || (apt-get update -q && apt-get install -y -q libtbb12)

clean:
	rm -rf dist out

# The emulators the platform tests run the Windows and aarch64 binaries under: Debian's wine, qemu-user and
# the aarch64 C library (as root, with apt-get); then zig's C library for every target built once (its MinGW
# CRT takes about 2 minutes the first time on a machine; zig caches it). Without them those runs skip with
# a message naming the tool (CI always has them: .ci/run calls this).
CROSS_PACKAGES := wine wine64 qemu-user libc6-arm64-cross
cross-tools: $(STAMP)
	@if command -v wine >/dev/null && command -v qemu-aarch64 >/dev/null && \
	  test -e /usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1; then echo "wine and qemu-user are installed"; \
	else apt-get install -y -q --no-install-recommends $(CROSS_PACKAGES) || \
	  (apt-get update -q && apt-get install -y -q --no-install-recommends $(CROSS_PACKAGES)); fi
	$(PY) -m tubular_dea_build.cross
