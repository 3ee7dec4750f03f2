# curiobot: `make up` runs the process set, `make test` the suite. Both create the
# virtual environment and install the project on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
ARGS ?=

.PHONY: up down test test-fast bench experiment status clean help

help:
	@echo "make up          start the process set (full scenario, real time, interactive); ARGS='--mode lockstep --steps 300'"
	@echo "make down        stop a running process set"
	@echo "make test        run the whole test suite"
	@echo "make bench       print the benchmark figures"
	@echo "make experiment  run the paper's experiment matrix (see README, Results)"
	@echo "make status      which services are alive, step, steps/s"

$(STAMP): pyproject.toml setup.py services/world/_raykernel.c
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

up: $(STAMP)
	$(BIN)/curiobot up $(ARGS)

down: $(STAMP)
	$(BIN)/curiobot down

status: $(STAMP)
	$(BIN)/curiobot status

test: $(STAMP)
	$(BIN)/python -m pytest $(ARGS)

test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not integration" $(ARGS)

bench: $(STAMP)
	$(BIN)/curiobot bench all

experiment: $(STAMP)
	$(BIN)/curiobot experiment $(ARGS)

clean:
	rm -rf $(VENV) build *.egg-info services/world/*.so
