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

# The long reader fuzz run (make test runs 2,000 inputs per reader); FUZZ_INPUTS per reader.
FUZZ_INPUTS ?= 50000
fuzz: $(STAMP)
	$(BIN)/python -m tests.reliability.fuzz_long --inputs $(FUZZ_INPUTS)

bench: $(STAMP)
	$(BIN)/python -m bench

lint: $(STAMP)
	$(BIN)/ruff check brdfdb cli reports tests bench samples

clean:
	rm -rf $(VENV) $(DEMO_DIR) build *.egg-info
