# MidSurf Kit. The two commands of the contract: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup demo test figures clean-venv

setup: $(STAMP)

# torch is installed first and pinned: an unpinned torch pulls a multi-GB CUDA build.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[notebooks,test]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/midsurf demo

test: $(STAMP)
	$(PY) -m pytest -q

figures: $(STAMP)
	$(VENV)/bin/midsurf figures

clean-venv:
	rm -rf $(VENV)

# make browser-check: JupyterLab + headless Chromium check of notebook 00
include notebooks/browser.mk
