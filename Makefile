# Two commands do everything on a fresh machine:
#   make demo   - set up, build, and run the main job (SCAPE training on NuFingers, laptop budget)
#   make test   - set up, build, and run the whole test suite (C++ ctest, pytest, HIL on vcan)
# and, for experiments:
#   make sweep ARGS="--envs nufingers --methods scape position --seeds 0 1 2 --workers 8"
#               - scape-sweep on an embedded Ray cluster inside a loopback-only network namespace
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.scape-deps
BUILT  := $(VENV)/.scape-built
JOBS   ?= $(shell nproc 2>/dev/null || echo 2)
CPP_TEST_BUILD := build/cpp-tests

# Debian packages: GoogleTest for the C++ tests; qemu, a stock kernel (it ships vcan) and busybox
# to boot the small VM in which the HIL tests get a SocketCAN bus where the host kernel has none;
# headless rendering (scape/rendering.py picks the backend): EGL through Mesa (libegl1, its Mesa
# vendor libegl-mesa0, the software/hardware drivers libgl1-mesa-dri, and libopengl0 + libgl1, the
# GL libraries PyOpenGL loads), else OSMesa (libosmesa6).
APT_PACKAGES := cmake g++ libgtest-dev qemu-system-x86 linux-image-amd64 busybox-static \
  libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libgl1 libosmesa6

.PHONY: demo test cpp-test pytest bench sweep system-deps build clean

demo: $(BUILT)
	$(VENV)/bin/scape-train --env nufingers --out runs/demo

test: cpp-test pytest

system-deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing Debian packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing >/dev/null; \
	  else \
	    echo "missing Debian packages:$$missing -- run: sudo apt-get install$$missing"; exit 1; \
	  fi; \
	fi

$(STAMP): pyproject.toml | system-deps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	# torch first and exactly pinned: it takes the CPU build.
	$(PIP) install -q torch==2.13.0
	$(PIP) install -q "scikit-build-core==0.11.*" "pybind11==3.*" mujoco==3.3.7 "pin[build]==4.1.0"
	$(PIP) install -q ".[test]" --no-build-isolation
	touch $@

$(BUILT): $(STAMP) $(shell find cpp scape hardware sim -type f -not -name "*.so" -not -path "*__pycache__*" 2>/dev/null) CMakeLists.txt pyproject.toml
	$(PIP) install -q . --no-deps --no-build-isolation
	touch $@

build: $(BUILT)

cpp-test: $(STAMP)
	cmake -S . -B $(CPP_TEST_BUILD) -DSCAPE_BUILD_TESTS=ON -DSCAPE_BUILD_PYTHON=OFF \
	  -DPython_EXECUTABLE=$(abspath $(PY)) -DCMAKE_BUILD_TYPE=Release >/dev/null
	cmake --build $(CPP_TEST_BUILD) -j $(JOBS)
	cd $(CPP_TEST_BUILD) && ctest --output-on-failure -j $(JOBS)

pytest: $(BUILT)
	$(VENV)/bin/pytest -q

# The embedded Ray cluster binds its servers to all interfaces of the machine; inside a private
# network namespace with only lo up every server binds 127.0.0.1 (docs/sweeps.md).
sweep: $(BUILT)
	$(VENV)/bin/scape-sweep --netns $(ARGS)

bench: $(BUILT)   # the quick benchmarks; the peer learners of bench/peers/ are training runs
	for b in $$(grep -l "__main__" bench/*.py); do echo "== $$b"; $(PY) $$b || exit 1; done   # not the shared modules

clean:
	rm -rf build $(VENV)
