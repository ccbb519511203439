# Two entry points, both usable on a fresh machine with only Python 3.11+:
#   make reproduce   set up .venv and run the workflow (snakemake --cores 2)
#   make test        set up .venv and run the test suite
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
SCALE ?=
SNAKEMAKE_ARGS ?=
# One test worker more than cores: several tests spend part of their time waiting on processes.
TEST_WORKERS ?= $(shell echo $$(( $$(nproc) + 1 )))

.PHONY: reproduce test venv clean-venv

$(STAMP): requirements.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -r requirements.lock
	$(VENV)/bin/python -m pip install --quiet --no-deps --no-build-isolation -e .
	$(VENV)/bin/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

venv: $(STAMP)

reproduce: $(STAMP)
	$(VENV)/bin/snakemake --cores 2 $(if $(SCALE),--config scale=$(SCALE)) $(SNAKEMAKE_ARGS)

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

clean-venv:
	rm -rf $(VENV)
