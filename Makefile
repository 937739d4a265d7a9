# longvil — two commands: `make demo` and `make test`. Everything else is a helper.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.longvil-installed
RAY_STAMP := $(VENV)/.longvil-ray-installed

.PHONY: setup test test-all check format demo clean browser-deps vision-docs

setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[all,dev]'
	@touch $(STAMP)

# The whole suite also runs the Ray executor's tests: the optional `ray` extra (docs/scale.md).
$(RAY_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install --quiet -e '.[all,dev,ray]'
	@touch $(RAY_STAMP)

# Headless Chromium + ChromeDriver for the report tests (Debian packages; skipped where apt is
# unavailable, and the browser tests then skip with a reason).
browser-deps:
	@if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then :; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  echo "installing chromium + chromium-driver for the browser tests"; \
	  (apt-get install -y -q chromium chromium-driver >/dev/null 2>&1 || \
	   (apt-get update -q >/dev/null 2>&1 && apt-get install -y -q chromium chromium-driver >/dev/null 2>&1)) || \
	  echo "warning: could not install chromium; browser tests will be skipped"; \
	else echo "note: no chromium and no root apt-get; browser tests will be skipped"; fi

# The fast tier runs on every core (pytest-xdist; a test file stays on one worker, so its
# module fixtures are built once): 3:25 on the idle 2-core machine against 5:30 in one process
# (2026-12-17; 3:35-3:45 against 6:10 beside a niced render).
# `make test PYTEST_WORKERS=0` runs it in one process.
PYTEST_WORKERS ?= auto
test: setup
	$(PY) -m pytest -q -m "not slow" -n $(PYTEST_WORKERS) --dist loadfile

test-all: setup $(RAY_STAMP) browser-deps
	$(PY) -m pytest -q

check: setup
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks
	$(VENV)/bin/mypy

# Regenerate docs/vision.md's tables of the vision thresholds from VisionConfig's fields.
vision-docs: setup
	$(PY) -m longvil.perception.config --write docs/vision.md

format: setup
	$(VENV)/bin/ruff format src tests benchmarks
	$(VENV)/bin/ruff check --fix src tests benchmarks

demo: setup
	$(VENV)/bin/longvil demo

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
