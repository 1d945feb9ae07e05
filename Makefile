VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

CASES_PAPER := fig2ab fig2c fig2def fig3 fig4 fig5a fig5b fig5c fig5d fig6 fig7 figS3

.PHONY: install test test-slow lint bench phase-diagram paper clean

install: $(STAMP)

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

test: install
	OMP_NUM_THREADS=1 $(PY) -m pytest -q

test-slow: install
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -m slow

lint: install
	$(VENV)/bin/ruff check .

bench: install
	OMP_NUM_THREADS=1 $(PY) bench/solve.py

phase-diagram: install
	OMP_NUM_THREADS=1 $(VENV)/bin/nlp run cases/default.yaml
	@echo "results: results/default/ (profiles.csv, boundaries.csv, phases.csv, *.png)"

paper: install
	for c in $(CASES_PAPER); do OMP_NUM_THREADS=1 $(VENV)/bin/nlp run cases/$$c.yaml || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache
