# Set-up and entry points. Both targets are idempotent: they create .venv when missing,
# install system libraries only when missing, and reinstall the package in editable mode.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
# three.js for the console, vendored at set-up (defined before the rules that name it: make
# expands a rule's prerequisites when it reads the rule)
THREE   := src/autosurg/console/static/vendor/VERSION
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test lint setup sysdeps ros clean

demo: setup
	$(BIN)/autosurg plan a && $(BIN)/autosurg run a --out out/demo

# The ROS episode tests run a real-time sim node and control loop as separate processes: they
# run after the rest, alone, so the other tests' load does not make their readings late.
test: lint
	$(BIN)/python -m pytest -q -n 2 --ignore=tests/test_ros_episode.py
	$(BIN)/python -m pytest -q tests/test_ros_episode.py

# Lint, format and types (configured in pyproject.toml); make test runs them first, and stops on a finding.
lint: setup
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy

setup: sysdeps $(STAMP) ros $(THREE)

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

# ROS 1 (Noetic-era) from Debian's own packages, for `autosurg sim-node` and `run --ros`: roscore,
# rospy, the message packages and the bag API. crtk_msgs is not packaged: autosurg.ros generates
# it from its shipped .msg files. autosurg.ros.install links the ROS modules into the venv
# (appended to sys.path, so Debian's numpy etc. never shadow the venv's). Without apt (not
# root, no network) the ROS tests skip and say why.
ROSPKGS := ros-core python3-rospy python3-geometry-msgs python3-sensor-msgs python3-std-msgs python3-rosbag python3-genpy
ros: $(STAMP)
	@missing=""; for p in $(ROSPKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing ROS 1 packages:$$missing"; \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; } \
	    || echo "warning: could not install$$missing; the ROS tests will skip"; \
	fi
	@if dpkg -s python3-rospy >/dev/null 2>&1; then PYTHONPATH=src $(BIN)/python -m autosurg.ros.install; fi

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install -q -e '.[bench,dev,campaign]'
	touch $(STAMP)

# three.js for the console's 3D view, fetched once with npm (autosurg.console.vendor)
$(THREE): $(STAMP)
	$(BIN)/python -m autosurg.console.vendor

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
