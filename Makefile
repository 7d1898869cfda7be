# Two entry points (see README): `make demo` and `make test`. Each sets up .venv itself.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m kinsreplay.demo

test: $(STAMP)
	$(BIN)/python -m pytest -q
	$(BIN)/ruff check kinsreplay tests benchmarks

lint: $(STAMP)
	$(BIN)/ruff check kinsreplay tests benchmarks

bench: $(STAMP)
	$(BIN)/python -m benchmarks.paper_repro

clean:
	rm -rf $(VENV) .pytest_cache

.PHONY: schemas
schemas: $(STAMP)
	$(BIN)/python -m grpc_tools.protoc -Ischemas --python_out=kinsreplay/schemas_pb --pyi_out=kinsreplay/schemas_pb schemas/kins/*.proto
