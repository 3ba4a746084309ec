# Two commands do all set-up on a fresh machine with Python 3.11:
#   make serve   - create .venv, install, run the service on 127.0.0.1:8000
#   make test    - create .venv, install with test extras, run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
HOST   ?= 127.0.0.1
PORT   ?= 8000

.PHONY: serve test venv bench container-test clean

# docker/constraints.txt pins every version (the image installs the same set), so a fresh clone
# tests exactly what ships; regenerate it with docker/lock.sh after changing dependencies.
# The editable install compiles solvers._native (C++17, g++): a change to its source reinstalls.
$(BIN)/.installed: pyproject.toml docker/constraints.txt setup.py $(wildcard solvers/native/*.cpp solvers/native/*.hpp)
	@command -v c++ >/dev/null || command -v g++ >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "no C++ compiler: installing g++ with apt-get"; apt-get update -qq && apt-get install -y -qq g++ >/dev/null; \
	  else echo "a C++17 compiler is needed to build solvers._native: install g++ (e.g. apt-get install g++)"; exit 1; fi; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -c docker/constraints.txt --upgrade pip
	$(BIN)/pip install -c docker/constraints.txt -e '.[test,bench,ray]'
	touch $@

venv: $(BIN)/.installed

serve: venv
	$(BIN)/stribeck serve --host $(HOST) --port $(PORT)

# pytest exits 5 when it collected no tests: that is a failure here.
test: venv
	$(BIN)/python -m pytest $(PYTEST_ARGS); rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

bench: venv
	$(BIN)/python bench/bench_resolvers.py
	$(BIN)/python bench/bench_simulation.py
	$(BIN)/python bench/bench_http.py

# Build the image with podman and test the running container (as root; see docs/container.md).
container-test: venv
	STRIBECK_PYTHON=$(abspath $(BIN))/python docker/test-deploy.sh

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
