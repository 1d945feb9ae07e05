VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# pytest processes for make test / test-slow (pytest-xdist); the suite's target is 2 cores
TEST_WORKERS ?= 2

CASES_PAPER := fig2ab fig2c fig2def fig3 fig4 fig5a fig5b fig5c fig5d fig6 fig7 figS3
CASES_3D := sphere3d spheroids3d vesicle3d

.PHONY: help install test test-slow lint bench phase-diagram paper results-3d clean-cache clean

# `make` alone prints this list. Each target's line is its `##` comment.
.DEFAULT_GOAL := help

help: ## list the targets (this text)
	@echo "usage: make TARGET   (every target but help and the clean ones installs .venv first)"
	@awk 'BEGIN {FS = ":.*## "} /^[a-z][a-z0-9-]*:.*## / {printf "  %-14s %s\n", $$1, $$2}' \
		$(MAKEFILE_LIST)

install: $(STAMP) ## create .venv and pip install -e '.[dev]' (again when pyproject.toml changes)

$(STAMP): pyproject.toml
	@echo "make: installing membrane-wrapping (import nlp) and its dependencies into $(VENV) (1-3 minutes the first time)"
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install -e '.[dev]'
	touch $(STAMP)

test: install ## the fast test suite (pytest, slow tests excluded)
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -n $(TEST_WORKERS)

test-slow: install ## the heavier validation tests only (pytest -m slow)
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -n $(TEST_WORKERS) -m slow

lint: install ## ruff check of the whole repository
	$(VENV)/bin/ruff check .

bench: install ## single-state benchmark: bench/solve.py -> bench/solve.json (bench/README.md)
	OMP_NUM_THREADS=1 $(PY) bench/solve.py

phase-diagram: install ## the main job: cases/default.yaml -> results/default/
	OMP_NUM_THREADS=1 $(VENV)/bin/nlp run cases/default.yaml
	@echo "results: results/default/ (profiles.csv, boundaries.csv, phases.csv, *.png)"

paper: install ## every figure case of the paper (cases/fig*.yaml) -> results/fig*/
	for c in $(CASES_PAPER); do OMP_NUM_THREADS=1 $(VENV)/bin/nlp run cases/$$c.yaml || exit 1; done

results-3d: install ## the axisymmetric 3D cases (cases/*3d.yaml) -> results/*3d/
	for c in $(CASES_3D); do OMP_NUM_THREADS=1 $(VENV)/bin/nlp run cases/$$c.yaml || exit 1; done
	OMP_NUM_THREADS=1 $(VENV)/bin/nlp design cases/design3d.yaml

clean-cache: ## remove the caches of finished profiles, results/*/.cache (the next run re-solves)
	rm -rf results/*/.cache

clean: ## remove .venv and .pytest_cache (keeps results/ and its caches: see clean-cache)
	rm -rf $(VENV) .pytest_cache
	@echo "make: kept results/ and the profile caches results/*/.cache (make clean-cache removes them)"
