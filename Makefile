# Set-up and everyday jobs. Every target creates .venv and installs into it first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_DIR := demo
DEMO_STORE := $(DEMO_DIR)/brdfdb.sqlite

.PHONY: install demo test bench lint samples clean fuzz

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

samples: $(STAMP)
	$(BIN)/python samples/generate.py

demo: $(STAMP)
	$(BIN)/python samples/generate.py --if-missing
	rm -rf $(DEMO_DIR) && mkdir -p $(DEMO_DIR)
	$(BIN)/brdfdb ingest --store $(DEMO_STORE) samples/*.astm samples/*.csv samples/*.binary samples/*.bsdf
	$(BIN)/brdfdb fit --store $(DEMO_STORE) --all --jobs 2 --select
	$(BIN)/brdfdb ls --store $(DEMO_STORE)
	$(BIN)/brdfdb report --store $(DEMO_STORE) --all -o $(DEMO_DIR)/report

test: $(STAMP)
	$(BIN)/ruff check brdfdb cli reports tests bench samples
	$(BIN)/python samples/generate.py --if-missing
	$(BIN)/python -m pytest -q

# The long fuzz run: the reader fuzz (make test runs 2,000 inputs per reader; FUZZ_INPUTS per
# reader here), then every property test of the reliability classes with FUZZ_SCALE times the
# examples make test gives it (tests/reliability/budget.py).
FUZZ_INPUTS ?= 50000
FUZZ_SCALE ?= 20
FUZZ_PROPERTY_TESTS := tests/reliability tests/export/test_scene_uris.py tests/test_measurement.py
fuzz: $(STAMP)
	$(BIN)/python -m tests.reliability.fuzz_long --inputs $(FUZZ_INPUTS)
	BRDFDB_FUZZ_SCALE=$(FUZZ_SCALE) $(BIN)/python -m pytest -q -p no:cacheprovider \
		-m hypothesis --hypothesis-show-statistics $(FUZZ_PROPERTY_TESTS)

bench: $(STAMP)
	$(BIN)/python -m bench

lint: $(STAMP)
	$(BIN)/ruff check brdfdb cli reports tests bench samples

clean:
	rm -rf $(VENV) $(DEMO_DIR) build *.egg-info
