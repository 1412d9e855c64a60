# MidSurf Kit. The two commands of the contract: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup demo test figures docs clean-venv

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

# make docs: API reference of midsurf_lib from its docstrings (pdoc) in docs/api/ (git-ignored).
# pdoc writes its warnings to stderr; the target fails when any stderr line is a warning.
DOCS_OUT := docs/api
DOCS_PACKAGE ?= midsurf_lib
DOCS_LOG := build/pdoc-stderr.log

docs: $(STAMP)
	rm -rf $(DOCS_OUT)
	mkdir -p $(dir $(DOCS_LOG))
	$(PY) docs/build_api.py --package $(DOCS_PACKAGE) --out $(DOCS_OUT) 2> $(DOCS_LOG) || { cat $(DOCS_LOG) >&2; exit 1; }
	@cat $(DOCS_LOG) >&2
	@n=$$(grep -ci 'warn' $(DOCS_LOG) || true); \
	  if [ "$$n" -gt 0 ]; then echo "make docs: $$n pdoc warning line(s), see above" >&2; exit 1; fi; \
	  echo "make docs: $(DOCS_OUT)/index.html, no warnings"

clean-venv:
	rm -rf $(VENV)

# make browser-check: JupyterLab + headless Chromium check of notebook 00
include notebooks/browser.mk
