# Two commands for a fresh Debian machine with Python 3.11:  make demo   and   make test
PY ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo demo-session test setup sysdeps clean

sysdeps:
	@bash scripts/ensure_sysdeps.sh

$(STAMP): pyproject.toml
	@$(MAKE) --no-print-directory sysdeps
	$(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q torch==2.13.0
	$(VPY) -m pip install -q -e '.[test]'
	@touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/fmlog demo

# one short closed-loop session: a human arm reaches into the robot's way (docs/sessions.md)
demo-session: $(STAMP)
	@mkdir -p recordings
	rm -rf recordings/demo-session  # fmlog session refuses a non-empty --out; the demo replaces its own
	$(VENV)/bin/fmlog scene --scenario human-reach --seed 1 --out recordings/demo-session.json
	$(VENV)/bin/fmlog session recordings/demo-session.json --init fm-2 --rate 5 --out recordings/demo-session
	@echo "view it: $(VENV)/bin/rerun recordings/demo-session/session.rrd"

test: $(STAMP)
	OMP_NUM_THREADS=2 $(VPY) -m pytest -q tests

clean:
	rm -rf $(VENV)
