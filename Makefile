# Two commands do all set-up on a fresh machine with Python 3.11 and g++:
#   make serve   - create .venv, install the service (runtime dependencies only), run it on 127.0.0.1:8000
#                  (HOST and PORT, else STRIBECK_HOST and STRIBECK_PORT, choose another address)
#   make test    - create .venv, install with every extra (all: plots, parquet; test, bench, ray; and
#                  Debian's chromium for the browser tests, when missing), run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: serve test venv browser bench container-test clean

# docker/constraints.txt pins every version (the image installs the same set), so a fresh clone
# tests exactly what ships; regenerate it with docker/lock.sh after changing dependencies.
# The editable install compiles solvers._native and solvers._kinematics (C++17, g++): a change to
# their sources reinstalls. --build-constraint holds the isolated build environment to the same
# pins (its Pinocchio and Boost must be the releases the venv runs).
# Two markers: .installed-runtime (the service alone, `make serve`) and .installed (everything,
# `make test`/`make bench`; it implies the runtime one). A venv made by `make serve` gets the
# extras at the first `make test`; one made by `make test` serves without reinstalling.
INSTALL_INPUTS := pyproject.toml docker/constraints.txt setup.py \
  $(wildcard solvers/native/*.cpp solvers/native/*.hpp solvers/native/*.h solvers/native/kinematics/*.cpp solvers/native/kinematics/*.hpp)
BUILD_PINS     := --build-constraint docker/constraints.txt
RUNTIME_MARKER := $(BIN)/.installed-runtime
FULL_MARKER    := $(BIN)/.installed

$(BIN)/python:
	@command -v c++ >/dev/null || command -v g++ >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "no C++ compiler: installing g++ with apt-get"; apt-get update -qq && apt-get install -y -qq g++ >/dev/null; \
	  else echo "a C++17 compiler is needed to build solvers._native and solvers._kinematics: install g++ (e.g. apt-get install g++)"; exit 1; fi; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q -c docker/constraints.txt --upgrade pip

$(RUNTIME_MARKER): $(INSTALL_INPUTS) | $(BIN)/python
	@if [ -f $(FULL_MARKER) ] && [ -z "$$(find $(INSTALL_INPUTS) -newer $(FULL_MARKER))" ]; then \
	  echo "$(VENV): the full install is up to date"; \
	else echo "$(BIN)/pip install -c docker/constraints.txt -e . $(BUILD_PINS)"; \
	  $(BIN)/pip install -c docker/constraints.txt -e . $(BUILD_PINS); fi
	touch $@

$(FULL_MARKER): $(INSTALL_INPUTS) | $(BIN)/python
	$(BIN)/pip install -c docker/constraints.txt -e '.[all,test,bench,ray]' $(BUILD_PINS)
	touch $@ $(RUNTIME_MARKER)

venv: $(FULL_MARKER)

# exec: the server replaces the recipe's shell, so SIGTERM sent to the server (or Ctrl-C) ends
# it after its graceful drain with status 0, and make then exits 0 too. (A SIGTERM sent to make
# itself ends make with 143 by make's own rule; the server still drains.)
# The address: HOST and PORT (`make serve PORT=9000`, or from the environment, as hosting
# platforms set PORT) become flags; without them the service reads STRIBECK_HOST and
# STRIBECK_PORT itself, and defaults to 127.0.0.1:8000.
serve: $(RUNTIME_MARKER)
	exec $(BIN)/stribeck serve $(if $(HOST),--host $(HOST)) $(if $(PORT),--port $(PORT))

# The browser tests (tests/ui) drive Debian's chromium through Playwright (Playwright's own
# browser download is not used). As root with apt-get (CI), the test set-up installs it when missing.
browser:
	@command -v chromium >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "no chromium: installing it with apt-get (for tests/ui)"; apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "chromium missing (apt-get install chromium): tests/ui will fail"; fi; }

# pytest exits 5 when it collected no tests: that is a failure here.
test: $(FULL_MARKER) browser
	$(BIN)/python -m pytest $(PYTEST_ARGS); rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

bench: $(FULL_MARKER)
	@command -v wrk >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  apt-get update -qq && apt-get install -y -qq wrk >/dev/null; } || echo "wrk missing: bench_http.py will say so"
	$(BIN)/python bench/bench_resolvers.py
	$(BIN)/python bench/bench_simulation.py
	$(BIN)/python bench/bench_http.py

# Build the image with podman and test the running container (as root; see docs/container.md).
container-test: venv
	STRIBECK_PYTHON=$(abspath $(BIN))/python docker/test-deploy.sh

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
