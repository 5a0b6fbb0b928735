# Two commands do all the set-up:  `make demo` (install + run the demo)  and  `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
EXTRAS ?= sim,speech,tts-gpl,vision,llm,ui,hardware,distributed,dev
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench screenshots install clean

$(STAMP): pyproject.toml scripts/system-deps.sh scripts/install.sh
	bash scripts/system-deps.sh
	PYTHON=$(PYTHON) EXTRAS=$(EXTRAS) bash scripts/install.sh
	touch $@

install: $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/nmm-hri demo --out out/demo

test: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: that is a failure here"; exit 1; fi; \
	exit $$rc

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/mypy

bench: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/nmm-hri bench all --out out/bench

# the documentation's screenshots (docs/screenshots/*.png), taken by the browser tests; a
# plain `make test` writes its screenshots into a temporary folder instead
screenshots: $(STAMP)
	NMM_HRI_SCREENSHOTS=$(CURDIR)/docs/screenshots MUJOCO_GL=egl $(PY) -m pytest tests/ui/test_page_e2e.py

clean:
	rm -rf $(VENV) out
