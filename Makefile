# One command each: `make demo` runs the main job, `make test` runs the tests.
# Both create the virtual environment on first use (`make setup` does only that).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: setup demo results test bench clean

# PIP_ARGS: extra pip options, e.g. the CPU-only torch index on a machine
# without a local CPU wheel (see the README)
PIP_ARGS ?=

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install $(PIP_ARGS) -e '.[dev]'
	touch $@

setup: $(BIN)/.installed

demo: setup
	$(BIN)/kbsdm demo

# every table of the README's Results section (about 45 min on 2 cores), in out/results/;
# the solves run in JOBS worker processes (default: one per core; the numbers do not change)
JOBS ?= auto
results: setup
	$(BIN)/kbsdm experiment all --jobs $(JOBS)

test: setup
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis build *.egg-info
