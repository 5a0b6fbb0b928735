# Two commands do all the set-up:  `make demo` (install + run the demo)  and  `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
EXTRAS ?= sim,speech,vision,llm,ui,hardware,distributed,dev
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench install clean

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

clean:
	rm -rf $(VENV) out
