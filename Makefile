# Two commands do all the set-up:  `make demo` (install + run the demo)  and  `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
EXTRAS ?= sim,speech,tts-gpl,vision,llm,ui,hardware,distributed,dev
STAMP := $(VENV)/.installed
# axe-core (npm) for the page's accessibility tests, in a cache of its own (not tracked)
AXE_VERSION := 4.14.1
AXE := .cache/npm/node_modules/axe-core/axe.min.js

.PHONY: demo test lint bench screenshots install clean

$(STAMP): pyproject.toml scripts/system-deps.sh scripts/install.sh
	bash scripts/system-deps.sh
	PYTHON=$(PYTHON) EXTRAS=$(EXTRAS) bash scripts/install.sh
	touch $@

install: $(STAMP)

$(AXE):
	command -v npm >/dev/null || { SUDO=""; [ "$$(id -u)" -ne 0 ] && SUDO="sudo"; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y \
	  -qq --no-install-recommends npm >/dev/null; }
	npm install --prefix .cache/npm --no-save --no-audit --no-fund --loglevel=error \
	  axe-core@$(AXE_VERSION)
	test -f $@

demo: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/nmm-hri demo --out out/demo

test: $(STAMP) $(AXE)
	NMM_HRI_AXE=$(CURDIR)/$(AXE) MUJOCO_GL=egl $(PY) -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: that is a failure here"; exit 1; fi; \
	exit $$rc

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/mypy

bench: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/nmm-hri bench all --out out/bench

# the documentation's screenshots (docs/screenshots/*.png): the page in each state on a
# desktop and a phone, taken by this command only (a test run writes no tracked file)
screenshots: $(STAMP)
	MUJOCO_GL=egl $(PY) -m nmm_hri.ui.screenshots --out docs/screenshots

clean:
	rm -rf $(VENV) out
