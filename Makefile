PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast lint docs figures clean

# Python's bytecode cache on, whatever the environment says: where PYTHONDONTWRITEBYTECODE
# is set, every `mrise` process a test or a sweep starts compiles the package's sources
# again (about 0.6 s of CPU each), and pytest rewrites every test module in each worker.
unexport PYTHONDONTWRITEBYTECODE

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/mrise demo

# pytest-xdist workers (1: one process; auto: every core). Tests sharing a costly fixture
# stay in one worker (--dist loadgroup; tests/conftest.py). Budget: docs/CONTRIBUTING.md.
TEST_WORKERS ?= 2
PYTEST := $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

test: $(STAMP)
	$(BIN)/python -m ruff check .
	$(PYTEST)

# Everything except the tests that build FMUs, start clusters or compile a loop beyond the
# letter's (marked slow: docs/CONTRIBUTING.md).
test-fast: $(STAMP)
	$(BIN)/python -m ruff check .
	$(PYTEST) -m "not slow"

# The generated docs: the ports table and the README's headline figure (the letter's Fig. 1).
docs: figures $(STAMP)
	$(BIN)/mrise ports --out docs/PORTS.md

figures: $(STAMP)
	$(BIN)/mrise run --compare --no-progress --out build/figures
	mkdir -p docs/img
	cp build/figures/fig1_positions.png docs/img/letter_fig1_positions.png

lint: $(STAMP)
	$(BIN)/python -m ruff check .

clean:
	rm -rf build out $(VENV)
