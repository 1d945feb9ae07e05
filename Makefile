VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install test test-slow lint bench phase-diagram clean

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
	@echo "make phase-diagram: not available yet (the phase-diagram issue has not landed)" >&2
	@exit 1

clean:
	rm -rf $(VENV) .pytest_cache
