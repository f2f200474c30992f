# Two entry points (README): `make run` sets up and runs the main job, `make test` sets up and runs the tests.
PYTHON ?= python3
VENV ?= .venv
# The CPU build of PyTorch. On a machine whose pip would pick a CUDA build, point
# TORCH_PIP_ARGS at PyTorch's CPU wheel index, e.g. TORCH_PIP_ARGS="--index-url <cpu index>".
TORCH_SPEC ?= torch==2.13.0
TORCH_PIP_ARGS ?=
BIN := $(VENV)/bin

.PHONY: setup run test lint docs bench reports clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $(TORCH_PIP_ARGS) "$(TORCH_SPEC)"
	$(BIN)/python -m pip install --quiet -e ".[dev,docs,onnx,cluster]"
	touch $@

run: setup
	$(BIN)/stewart-train
	@echo "Browse the runs: $(BIN)/mlflow ui --backend-store-uri sqlite:///$(CURDIR)/mlflow.db, then the link above"

# Two test processes (pytest-xdist); FAST=1 leaves out the slow tests (real processes and signals), which CI runs.
PYTEST_ARGS ?= -n auto --dist loadgroup --durations 15 $(if $(FAST),-m "not slow")

test: setup lint
	$(BIN)/python -m pytest $(PYTEST_ARGS)

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# The documentation site (guides, architecture, API reference from the docstrings) into site/; CI builds it strict
# (not --quiet: mkdocs then drops its warnings before strict can count them).
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# Every committed report rebuilt from nothing into one store (.reports/$(SCALE)) from one commit; resumable.
# SCALE=smoke runs the same steps at smoke size in minutes, its reports into .reports/smoke/reports;
# WORKERS=N runs N workers side by side in each sweep step (docs/sweeps.md says when that pays).
SCALE ?= full
WORKERS ?= 1
reports: setup
	$(BIN)/stewart-reports --scale $(SCALE) --workers $(WORKERS)

bench: setup
	$(BIN)/stewart-benchmark kinematics --out reports/kinematics.md
	$(BIN)/stewart-benchmark data --out reports/data.md

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache site
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
