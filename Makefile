# 6-MVP toolkit. Two commands set up everything on a fresh clone:
#   make simulate SCENARIO=trial2     the main job
#   make test                         the test suite
# Both create the virtual environment (.venv), install the pinned
# dependencies and compile the FMUs first.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
SCENARIO ?= trial2
PLANT  ?=
MASTER ?=

.PHONY: venv fmus export test simulate bench screenshots study clean

venv: $(VENV)/.installed

$(VENV)/.installed: python/requirements.txt python/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r python/requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e python
	touch $@

# Compile the committed source FMUs (fmus/*.fmu) into fmus/build/ (fmpy + CMake).
fmus: venv
	$(PY) -m mvp build

# Regenerate the source FMUs from modelica/ (needs the FMI-enabled Rumoca,
# which this target builds once and caches outside the checkout).
export: venv
	$(PY) -m mvp export

# The suite on both cores (pytest-xdist), then the timing- and signal-sensitive tests alone.
test: fmus
	$(PY) -m pytest -q -n 2 -m "not serial" tests
	$(PY) -m pytest -q -m serial tests

# LIVE=1 serves the operator's live view (PORT= its port), REALTIME= paces the run (simulated s per wall s)
simulate: fmus
	$(PY) -m mvp simulate $(SCENARIO) $(if $(PLANT),--plant $(PLANT)) $(if $(MASTER),--master $(MASTER)) \
		$(if $(LIVE),--live) $(if $(PORT),--port $(PORT)) $(if $(REALTIME),--realtime $(REALTIME))

bench: fmus
	$(PY) -m mvp bench

# The live view's and report.html's screenshots in python/mvp/live/ (headless Chromium)
screenshots: fmus
	$(PY) -m mvp screenshots

# A robustness study (scenarios/studies/<STUDY>.toml) on Dask: SAMPLES=, WORKERS=, SCHEDULER=tcp://host:port
STUDY ?= payload-uncertainty
study: fmus
	$(PY) -m mvp study $(STUDY) $(if $(SAMPLES),--samples $(SAMPLES)) $(if $(WORKERS),--workers $(WORKERS)) $(if $(SCHEDULER),--scheduler $(SCHEDULER))

clean:
	rm -rf fmus/build results
