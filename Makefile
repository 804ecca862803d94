# The two commands a newcomer types: `make run` and `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
SCENARIO ?= paper-fig4
# the run folder of SCENARIO: logs/<its name> (a preset's name is the preset's)
RUN ?= logs/$(shell $(BIN)/python -c 'import sys, harness; print(harness.load(sys.argv[1]).name)' $(SCENARIO))

$(BIN)/lbcs-harness: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

.PHONY: run test lint typecheck check mutation readme-results screenshots
run: $(BIN)/lbcs-harness  ## both engines on a paper preset; recording and report in logs/
	$(BIN)/lbcs-harness run $(SCENARIO)

test: $(BIN)/lbcs-harness  ## the whole test suite
	$(BIN)/python -m pytest -q

lint: $(BIN)/lbcs-harness
	$(BIN)/ruff check .

typecheck: $(BIN)/lbcs-harness  ## pyright (basic mode, [tool.pyright] in pyproject.toml; basedpyright's build) with the venv's packages
	$(BIN)/basedpyright --pythonpath $(BIN)/python

mutation: $(BIN)/lbcs-harness  ## seeded bugs against the tests that cover them; last line: the score
	$(BIN)/python tools/mutation.py

readme-results: $(BIN)/lbcs-harness  ## rewrite the README's results section from fresh preset runs
	$(BIN)/python tools/readme_results.py

screenshots: $(BIN)/lbcs-harness  ## the recording's default views as PNG: $(RUN)/screenshots/ (make run first)
	$(BIN)/python tools/screenshots.py $(RUN)
