# curiobot: `make up` runs the process set, `make test` the suite. Both create the
# virtual environment and install the project on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
ARGS ?=
UP ?= --scenario gripping --view
# the demo `make up` runs: gripping, interactive, real time, with a live view — a person at
# `curiobot tutor` sees grips within minutes; ARGS="--scenario full" for the arena,
# ARGS=--no-view without the live view

.PHONY: help up down status test test-fast lint format typecheck bench experiment docs lock clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([a-z-]+):.*## (.*)/  make \1\t\2/' | expand -t 20

$(STAMP): pyproject.toml constraints.txt setup.py services/world/_raykernel.c
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[all,rl,dev]"
	touch $(STAMP)

up: $(STAMP)  ## start the process set (gripping, real time, interactive, live view); ARGS='--scenario full', '--no-view'
	$(BIN)/curiobot up $(UP) $(ARGS)

down: $(STAMP)  ## stop a running process set
	$(BIN)/curiobot down

status: $(STAMP)  ## which services are alive, step, steps/s
	$(BIN)/curiobot status

test: lint typecheck  ## lint, type check, then the whole test suite (ARGS go to pytest)
	$(BIN)/python -m pytest $(ARGS)

test-fast: $(STAMP)  ## the suite without the integration tests (real zenoh, real processes)
	$(BIN)/python -m pytest -m "not integration" $(ARGS)

lint: $(STAMP)  ## ruff check and ruff format --check
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)  ## apply ruff's fixes and formatting
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

typecheck: $(STAMP)  ## mypy: strict on shared/ and the service cores, checked elsewhere
	$(BIN)/mypy

bench: $(STAMP)  ## print the benchmark figures
	$(BIN)/curiobot bench all

experiment: $(STAMP)  ## the paper's experiment matrix (see README, Results); ARGS='--seeds 20 ...'
	$(BIN)/curiobot experiment $(ARGS)

docs: $(STAMP)  ## build the documentation site into build/site (strict: a broken link fails)
	$(BIN)/python docs/make_api.py
	$(BIN)/python docs/make_results.py
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

lock: $(STAMP)  ## rewrite constraints.txt with the exact versions installed in .venv
	{ head -2 constraints.txt; $(BIN)/python -m pip freeze --exclude-editable; } > constraints.new && mv constraints.new constraints.txt

clean:  ## remove the virtual environment and build products
	rm -rf $(VENV) build *.egg-info services/world/*.so
