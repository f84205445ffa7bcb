# jawlab: `make book` builds the book, `make test` runs the tests (all but the slow and
# cluster ones; `make test-all` runs every test; PYTEST_ARGS adds pytest options to either).
# Both create $(VENV) (default .venv) from environment.lock on first use (hash-checked,
# pinned), with $(PYTHON): `make test PYTHON=python3.12`, or beside the default venv
# `make test PYTHON=python3.13 VENV=.venv-3.13`.  A venv made with another Python version
# is recreated, never reused.

PYTHON    ?= python3
VENV      ?= .venv
SUPPORTED := 3.11 3.12 3.13
PYVER     := $(shell $(PYTHON) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null)
PY        := $(VENV)/bin/python
PYTEST_ARGS ?=
STAMP     := $(VENV)/.jawlab-installed-py$(PYVER)

# An unsupported or missing Python stops here, in one line, before anything is created.
ifneq ($(filter-out lock clean,$(or $(MAKECMDGOALS),venv)),)
ifeq ($(filter $(PYVER),$(SUPPORTED)),)
$(error jawlab needs Python 3.11, 3.12 or 3.13, but PYTHON=$(PYTHON) is $(if $(PYVER),Python $(PYVER),not runnable); pick one with e.g. make test PYTHON=python3.12)
endif
endif

.PHONY: venv test test-all book lint bench lock clean

# Python writes each module's bytecode (__pycache__) the first time it imports it, and every
# later process reads it, but not where PYTHONDONTWRITEBYTECODE is set (some machines set it
# in every shell, as the 2-core machines this project is developed on do).  There, with the
# venv installed without bytecode (--no-compile below), every process compiled every module
# it imported from source again: `import jawlab.experiments` took 6.8 s instead of 2.7 s,
# and every notebook kernel, worker and CLI call of the tests and the book paid it (the
# tests `make test` runs: 488 s instead of 265 s).  The recipes here run without it.
unexport PYTHONDONTWRITEBYTECODE

venv: $(STAMP)

# --no-deps: the lock is the whole environment for each Python, markers included (labmaze,
# which dm-control lists but jawlab never imports, has no wheel for 3.13 and is left out there).
# --no-compile: pip would byte-compile every module of every package (half of the install's
# 2 minutes on a 2-core machine); Python compiles a module when it is first imported instead,
# and only the modules jawlab and the book import ever are.
# python -m jawlab.solvers.kernel then compiles the kernel into numba's cache, once (45 s on
# one core).  Left to first use, every process that solved before any had written the cache
# compiled it again.  Measured once on a fresh clone: `make book` took 693 s of CPU (367 s
# wall) compiling as it went, and 602 s (336 s) after this step, 648 s (381 s) with it; and
# in CI the tests started beside the book no longer compile it a third time.
$(STAMP): environment.lock pyproject.toml
	@old=$$($(PY) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null); \
	if [ -n "$$old" ] && [ "$$old" != "$(PYVER)" ]; then \
	  echo "$(VENV) was made with Python $$old: recreating it with $(PYTHON) (Python $(PYVER))"; fi
	$(PYTHON) -m venv --clear $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes --no-deps --no-compile -r environment.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m jawlab.solvers.kernel
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest $(PYTEST_ARGS)

# -m "" clears the default selection in pyproject.toml (not slow and not cluster).
test-all: $(STAMP)
	$(PY) -m pytest -m "" $(PYTEST_ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check jawlab tests benchmarks

book: $(STAMP)
	$(PY) -m jawlab.book build

bench: $(STAMP)
	$(PY) benchmarks/solvers.py

# Re-pin every dependency (needs network and uv); commit the result.  One universal lock for
# Python 3.11-3.13 on every platform PyPI has wheels for, with environment markers; pins
# already in environment.lock are kept where they still resolve (add --upgrade to bump).
# The override drops dm-control's labmaze on 3.13 (its last release, 1.0.6, has no cp313
# wheel and its sdist needs Bazel); dm_control.mjcf, all jawlab uses, does not import it.
lock:
	echo "labmaze ; python_full_version < '3.13'" | \
	uv pip compile --universal --python-version 3.11 --no-python-downloads --generate-hashes \
	  --override /dev/stdin --custom-compile-command "make lock" requirements.in -o environment.lock

clean:
	rm -rf _build out .pytest_cache
