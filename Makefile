# Two commands for a newcomer (see README.md):
#   make run    set up .venv and run the main job
#   make test   set up .venv and run the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup run test clean clean-cache

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[test]'
	touch $(STAMP)

run: setup
	$(BIN)/rutlab run

test: setup
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

clean-cache:
	find src -name '*.nbi' -o -name '*.nbc' | xargs rm -f
	rm -rf .numba_cache

clean: clean-cache
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
