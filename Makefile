# Two commands for a fresh machine with only Python >= 3.10:
#   make demo   simulate the small dataset, extract features, train and evaluate, print the table
#   make test   run the test suite
# Both create .venv on first use and install everything wbtm needs into it.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.wbtm-installed
# torch pinned to the CPU wheel these machines carry; an unbounded torch pulls a CUDA build.
TORCH  ?= torch==2.13.0

.PHONY: demo test bench clean-venv

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH)"
	$(PY) -m pip install --quiet -e ".[dev,launchers,bench]"
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest

demo: $(STAMP)
	$(VENV)/bin/wbtm-eval experiment=demo

bench: $(STAMP)
	$(VENV)/bin/wbtm-bench

clean-venv:
	rm -rf $(VENV)
