# Two commands do all set-up: `make demo` (the main job on the default drive) and
# `make test` (the test suite). Both create .venv and install the package into it.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: demo test test-slow test-slow-ci test-oldest bench docs lint clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,docs]'
	touch $@

demo: $(BIN)/.installed
	@mkdir -p $(OUT)
	$(BIN)/leadscrew report --out $(OUT)/report
	@for m in threads supports 3dof; do \
	  $(BIN)/leadscrew export --model $$m -o $(OUT)/$$m.mat || exit 1; \
	  $(BIN)/leadscrew export --model $$m -o $(OUT)/$$m.json || exit 1; \
	done

test: $(BIN)/.installed
	$(BIN)/python -m pytest -n 2 -q

test-slow: $(BIN)/.installed
	$(BIN)/python -m pytest -n 2 -q -m slow

# the fast subset of the slow reproductions that CI runs
test-slow-ci: $(BIN)/.installed
	$(BIN)/python -m pytest -q -m slow -k fig7_09

# the suite against the oldest allowed dependencies, in a separate environment
OLDEST := .venv-oldest
$(OLDEST)/.installed: pyproject.toml .ci/oldest.txt
	$(PYTHON) -m venv $(OLDEST)
	$(OLDEST)/bin/python -m pip install --quiet --upgrade pip
	$(OLDEST)/bin/python -m pip install --quiet -r .ci/oldest.txt -e '.[test]'
	touch $@

test-oldest: $(OLDEST)/.installed
	$(OLDEST)/bin/python -m pytest -n 2 -q -p no:cacheprovider

bench: $(BIN)/.installed
	$(BIN)/python -m benchmarks

docs: $(BIN)/.installed
	$(BIN)/sphinx-build -q -W --keep-going -b html docs docs/_build/html

lint: $(BIN)/.installed
	$(BIN)/ruff check src tests studies benchmarks

clean:
	rm -rf $(VENV) $(OLDEST) $(OUT) .pytest_cache .hypothesis
