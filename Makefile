# scararepro: `make help` lists the targets. CI calls these targets as they are.
PY      ?= .venv/bin/python
VENV    ?= .venv
RUNS    ?= runs
REPORTS ?= reports
export MPLBACKEND := Agg

.DEFAULT_GOAL := help
.PHONY: help install test lint format typecheck reproduce bench studies robot-studies mutation clean

help: ## Show this help
	@grep -hE '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*?## "}{printf "  %-12s %s\n", $$1, $$2}'

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[dev,pdf,distributed,bench,ros,mujoco,robots]'
	@touch $@

install: $(VENV)/.installed ## Create .venv and install the package with all extras

test: install ## Run the test suite (unit, property, doctest); exit 5 (no tests) counts as a failure
	$(PY) -m pytest tests scararepro README.md --doctest-modules --doctest-glob=README.md

lint: install ## ruff lint + format check, mypy type check, import layers, no import circles
	$(VENV)/bin/ruff check scararepro tests benchmarks .ci
	$(VENV)/bin/ruff format --check scararepro tests benchmarks .ci
	$(VENV)/bin/mypy scararepro
	$(VENV)/bin/lint-imports
	$(PY) .ci/import_cycles.py

format: install ## Apply ruff format and autofixes
	$(VENV)/bin/ruff format scararepro tests benchmarks .ci
	$(VENV)/bin/ruff check --fix scararepro tests benchmarks .ci

reproduce: install ## Both paper experiments + the sweep studies, the report (HTML + PDF), its check
	$(VENV)/bin/scararepro reproduce . --out $(RUNS) --reports $(REPORTS)

studies: install ## Run every sweep study in configs/studies/*.yaml (resumes; see docs/sweeps.md)
	@set -e; for f in configs/studies/*.yaml; do \
		echo "== $$f"; $(VENV)/bin/scararepro sweep $$f --out $(RUNS); \
	done

robot-studies: install ## The robots studies (configs/studies/robots/*.yaml; robots extra; not in reproduce)
	@set -e; for f in configs/studies/robots/*.yaml; do \
		echo "== $$f"; $(VENV)/bin/scararepro sweep $$f --out $(RUNS); \
	done

bench: install ## Benchmarks: per-step time and throughput, as ratios to the fastest
	$(PY) benchmarks/run.py

mutation: ## Mutation score per core module (mutmut, own unit tests only; slow, not in CI)
	bash .ci/mutation

clean: ## Remove results, reports and caches (not the venv)
	rm -rf $(RUNS) $(REPORTS)/* .pytest_cache .mypy_cache .ruff_cache .hypothesis
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
