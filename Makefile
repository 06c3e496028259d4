# `make demo` and `make test` each build .venv from the tested versions, then run.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test bench docs clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -c constraints.txt -e '.[dev,robots]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/bmc demo --out results/demo

test: $(STAMP)
	$(VENV)/bin/ruff check src tests docs/hooks
	$(VENV)/bin/ruff format --check src tests docs/hooks
	$(VENV)/bin/lint-imports
	$(VENV)/bin/pytest -q
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -d site

bench: $(STAMP)
	$(VENV)/bin/bmc bench --json

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -d site

clean:
	rm -rf $(VENV) results site
