# fest: two commands. `make run` runs the main job, `make test` runs every check CI runs.
# Everything runs with the project's own virtual environment (.venv), created when missing.
# Installing is skipped while the stamp in .venv is newer than pyproject.toml.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
RUN_STAMP := $(VENV)/.fest-installed-run
DEV_STAMP := $(VENV)/.fest-installed-dev
BROWSER_STAMP := $(VENV)/.fest-installed-browser
# Tests run on every core (pytest-xdist); nbval keeps each notebook on one worker (loadfile).
JOBS ?= auto
NBVAL_FLAGS := --nbval --nbval-current-env --nbval-cell-timeout=120 \
               --nbval-sanitize-with tests/nbval_sanitize.cfg -n $(JOBS) --dist loadfile

export PYTHONHASHSEED := 0
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: help run test test-browser lint pytest nbval notebooks docs site lab install install-dev clean

help:
	@echo "make run           install fest in $(VENV) and run 'fest reproduce --quick'"
	@echo "make test          install fest[dev,compare,cluster,site]; ruff, pytest (with doctests), nbval"
	@echo "make docs          regenerate docs/api.md from the docstrings"
	@echo "make site          build the static site (README, docs, notebooks) into site/"
	@echo "make test-browser  install chromium (apt-get) and fest[browser]; notebook 06 in JupyterLab"
	@echo "make notebooks     re-execute every notebook in place (commit the result)"
	@echo "make lab           start JupyterLab in notebooks/ from $(VENV)"
	@echo "make clean         remove $(VENV), caches and build files"

run: $(RUN_STAMP)
	$(VENV)/bin/fest reproduce --quick --workers $$(nproc)

# TQDM_DISABLE: no progress bars in CI logs; notebooks are executed with the same setting.
test lint pytest nbval notebooks: export TQDM_DISABLE := 1

test: lint pytest nbval

# No whole-run time limit: a slow machine gives a slow green run. A hang is caught per test
# (pytest-timeout, pyproject.toml) and per notebook cell (--nbval-cell-timeout).
lint: $(DEV_STAMP)
	$(PY) -m ruff check .

pytest: $(DEV_STAMP)
	$(PY) -m pytest -n $(JOBS) --durations=15

# pytest exits 5 when it collects nothing: that must fail too, and say why.
nbval: $(DEV_STAMP)
	$(PY) -c "import matplotlib.pyplot"  # warm the font cache before any kernel starts
	rc=0; $(PY) -m pytest $(NBVAL_FLAGS) notebooks/ || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "nbval collected no notebook in notebooks/" >&2; fi; \
	exit $$rc

# README, docs and the executed notebooks as static HTML in site/ (git-ignored), offline.
site: $(DEV_STAMP)
	NO_MKDOCS_2_WARNING=1 timeout 300 $(PY) tools/build_site.py --out site

# The end-to-end tests (tests/browser, collected only with --browser): JupyterLab and the
# static site in headless chromium. Debian's chromium package, not `playwright install`
# (no browser downloads here).
test-browser: $(BROWSER_STAMP)
	@command -v chromium > /dev/null || { \
	  if [ "$$(id -u)" -ne 0 ]; then \
	    echo "chromium is missing; install it as root: apt-get install -y chromium" >&2; exit 1; fi; \
	  echo "installing chromium (apt-get)"; \
	  timeout 600 apt-get update > $(VENV)/apt-get.log 2>&1 \
	    && DEBIAN_FRONTEND=noninteractive timeout 600 apt-get install -y chromium \
	       >> $(VENV)/apt-get.log 2>&1 \
	    || { tail -n 40 $(VENV)/apt-get.log >&2; exit 1; }; }
	rc=0; $(PY) -m pytest --browser tests/browser || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "no browser test collected in tests/browser" >&2; fi; \
	exit $$rc

# the API reference from the docstrings (tests/test_docs.py fails when it is stale)
docs: $(DEV_STAMP)
	$(PY) tools/make_api_docs.py

# JupyterLab from the project's environment (the dev extra installs it), in the notebooks' folder.
lab: $(DEV_STAMP)
	$(VENV)/bin/jupyter lab --notebook-dir=notebooks

notebooks: $(DEV_STAMP)
	$(PY) -c "import matplotlib.pyplot"
	$(PY) tools/run_notebooks.py

$(BROWSER_STAMP): pyproject.toml constraints.txt $(DEV_STAMP)
	timeout 900 $(PY) -m pip install --no-compile -c constraints.txt -e ".[dev,compare,cluster,site,browser]" > $(VENV)/pip-install.log 2>&1 \
	  || { tail -n 40 $(VENV)/pip-install.log >&2; exit 1; }
	touch $@

install: $(RUN_STAMP)
install-dev: $(DEV_STAMP)

$(PY):
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 10) and "fest needs Python >= 3.10")'
	$(PYTHON) -m venv $(VENV)

# Editable installs, so the stamps stay valid while the sources change. pip prints harmless
# warnings about extra package indexes: its output goes to a log shown only on failure.
# --no-compile: Python compiles what is imported when it is first imported; pip would compile
# every installed file (a third of the install's time).
$(RUN_STAMP): pyproject.toml constraints.txt | $(PY)
	timeout 900 $(PY) -m pip install --no-compile -c constraints.txt -e . > $(VENV)/pip-install.log 2>&1 \
	  || { tail -n 40 $(VENV)/pip-install.log >&2; exit 1; }
	$(PY) -c "import matplotlib.pyplot"
	touch $@

$(DEV_STAMP): pyproject.toml constraints.txt | $(PY)
	timeout 900 $(PY) -m pip install --no-compile -c constraints.txt -e ".[dev,compare,cluster,site]" > $(VENV)/pip-install.log 2>&1 \
	  || { tail -n 40 $(VENV)/pip-install.log >&2; exit 1; }
	$(PY) -c "import matplotlib.pyplot"
	touch $@ $(RUN_STAMP)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .hypothesis
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
