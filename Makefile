# drake_bridge: two commands do everything on a fresh machine with Python 3.11.
#   make demo   - set up .venv if missing, install, run the main job on the default scenario
#   make test   - set up .venv if missing, install, run the whole test suite
#   make notebooks - install JupyterLab and open the notebooks
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
INSTALLED := $(VENV)/.installed
OUT ?= out

.PHONY: demo test test-slow lint bench notebooks setup clean

setup: $(INSTALLED)

# Re-install when the project's dependencies change.
$(INSTALLED): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $@

# The main job: the whole lab on the default scenario with the lab's design; the last
# line printed is the outcome (stands, levels, span).
demo: $(INSTALLED)
	$(VENV)/bin/drake-bridge build --design lab --out $(OUT)/demo --html

# -n auto: one pytest worker per core (pytest-xdist); every test is independent of the others.
test: $(INSTALLED)
	$(PY) -m pytest -q -n auto

# Lint (ruff, configured in pyproject.toml) of the package, its tests and benchmarks, and the
# type check (mypy, configured there too) of the package.
lint: $(INSTALLED)
	$(VENV)/bin/ruff check drake_bridge tests benchmarks
	$(VENV)/bin/mypy drake_bridge

# Long end-to-end runs (@pytest.mark.slow); exit 5 ("no tests collected") is not a failure.
test-slow: $(INSTALLED)
	$(PY) -m pytest -q -n auto -m slow || test $$? -eq 5

# JupyterLab (the `notebooks` extra) in the same environment, opened on notebooks/
# (JUPYTER_ARGS=--no-browser on a machine without a browser: it prints the URL).
notebooks: $(INSTALLED)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test,notebooks]'
	$(VENV)/bin/jupyter lab notebooks/ $(JUPYTER_ARGS)

bench: $(INSTALLED)
	$(PY) benchmarks/kinematics.py
	$(PY) benchmarks/simulation.py
	$(PY) benchmarks/time_step.py
	$(PY) benchmarks/design.py
	$(PY) benchmarks/longest.py --out out/bench/longest
	$(PY) benchmarks/planning.py
	$(PY) benchmarks/perception.py
	$(PY) benchmarks/build.py
	$(PY) benchmarks/campaign.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
