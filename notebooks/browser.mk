# MidSurf Kit: the browser check of the notebooks (issue 8).
# Included from the main Makefile with:   include notebooks/browser.mk
# (after PY and STAMP are defined). Usable alone too:
#   make -f Makefile -f notebooks/browser.mk browser-check
#
# JupyterLab starts headless, notebook 00 opens in headless Chromium (Debian's package,
# driven by the Playwright Python package: no browser download), the 3D view must render
# and the theta slider must change the groups. Result: build/browser_check/result.json.

CHROMIUM ?= /usr/bin/chromium
SUDO     ?= $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)
BROWSER_PIP := "playwright>=1.40" "trame-pyvista>=0.3" "anywidget>=0.9"

.PHONY: browser-check browser-deps

browser-deps: | $(STAMP)
	@test -x $(CHROMIUM) || $(SUDO) apt-get install -y --no-install-recommends chromium \
	  || { $(SUDO) apt-get update && $(SUDO) apt-get install -y --no-install-recommends chromium; }
	$(PY) -m pip install --quiet $(BROWSER_PIP)

browser-check: browser-deps
	PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 CHROMIUM=$(CHROMIUM) $(PY) benchmarks/browser_check.py
