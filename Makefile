# circlepose: `make test` and `make paper` each set up everything they need
# (a .venv with the project, and libllvm19 when no LLVM >= 16 is present) and
# are safe to run twice: the venv is rebuilt only when pyproject.toml changes.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PYTEST_ARGS ?= -n 2

.PHONY: test paper setup llvm bench clean

test: setup
	$(PY) -m pytest $(PYTEST_ARGS)

paper: setup
	$(VENV)/bin/circlepose paper

bench: setup
	for b in bench/bench_*.py; do $(PY) $$b || exit 1; done

setup: llvm $(STAMP)

# Mitsuba's llvm_ad_* variants abort on LLVM < 16 (Debian 12 ships 14).
llvm:
	@if ldconfig -p | grep -qE 'libLLVM(-|\.so\.)(1[6-9]|[2-9][0-9])'; then :; else \
	  echo "circlepose: no LLVM >= 16 found; installing libllvm19 for Mitsuba's LLVM variants"; \
	  SUDO=$$([ "$$(id -u)" -eq 0 ] || echo sudo); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq libllvm19; \
	fi

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

clean:
	rm -rf $(VENV) out .pytest_cache
