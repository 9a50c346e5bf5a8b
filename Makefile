# Set-up and entry points. Both targets are idempotent: they create .venv when missing,
# install system libraries only when missing, and reinstall the package in editable mode.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test setup sysdeps clean

demo: setup
	$(BIN)/autosurg plan a && $(BIN)/autosurg run a --out out/demo

test: setup
	$(BIN)/python -m pytest -q -n 2

setup: sysdeps $(STAMP) $(THREE)

# Open3D's wheel links libusb; MuJoCo's offscreen renderer needs EGL and OpenGL; the tests
# open the episode report and the live console in Debian's headless Chromium; npm fetches
# three.js for the console's 3D view once, at set-up time (served locally at run time).
SYSLIBS := libusb-1.0-0 libegl1 libgl1 libgomp1 chromium
sysdeps:
	@missing=""; for p in $(SYSLIBS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing system libraries:$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	fi
	@command -v npm >/dev/null 2>&1 || { echo "installing npm"; apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm; }

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install -q -e '.[bench,dev]'
	touch $(STAMP)

# three.js for the console's 3D view, fetched once with npm (autosurg.console.vendor)
THREE   := src/autosurg/console/static/vendor/VERSION
$(THREE): $(STAMP)
	$(BIN)/python -m autosurg.console.vendor

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
