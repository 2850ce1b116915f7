# One command each on a fresh machine: `make demo`, `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@# compile the numba kernels now, one part per core, so no first run waits for them
	$(PY) -m magnasketch.warmup flight & pid=$$!; $(PY) -m magnasketch.warmup other && wait $$pid
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/magnasketch demo

test: $(STAMP)
	$(PY) -m ruff check src tests benchmarks
	$(PY) -m pytest -n 2 --dist loadgroup --no-loadscope-reorder

lint: $(STAMP)
	$(PY) -m ruff check src tests benchmarks

bench: $(STAMP)
	$(PY) benchmarks/mpc.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
