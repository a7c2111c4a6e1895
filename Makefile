# The two commands: `make demo` (command 1) and `make test` (command 2). Both create .venv.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# Reinstall when the dependencies change.
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | sha1sum | cut -c1-12)

.PHONY: demo test lint bench

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	@# The CPU wheel first, so no dependency can pull a multi-GB CUDA build of torch.
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	rm -f $(VENV)/.installed-*
	touch $@

demo: $(STAMP)
	$(BIN)/sidewalk demo  # ends by serving the REST API (Ctrl-C stops it)

# The suite on SQLite, then on a throwaway PostgreSQL (skipped, with a note, where PostgreSQL is
# not installed); extra pytest arguments: make test ARGS="-k foo".
test: $(STAMP)
	PYTHON=$(BIN)/python bash scripts/test.sh $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python bench/run_all.py
