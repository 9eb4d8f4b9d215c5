# slidewave: the two commands of the quick start are `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install demo test validate bench clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

# a small real case (dam break, 128x48 cells, 0.3 s) and its plots
demo: $(STAMP)
	$(BIN)/slidewave run examples/dam_break.toml --out runs/demo
	$(BIN)/slidewave plot runs/demo
	@echo "demo outputs: runs/demo (fields.pvd for ParaView, probes/*.csv, summary.json); plots: runs/demo/plots/"

test: $(STAMP)
	$(BIN)/pytest -q

# the long versions: full-resolution validation runs that reproduce the reference figures
validate: $(STAMP)
	$(BIN)/pytest -q -m validation
	$(BIN)/python validation/dam_break.py
	$(BIN)/python validation/lid_cavity.py
	$(BIN)/python validation/oblique_bagnold.py
	$(BIN)/python validation/roll_waves.py
	$(BIN)/python validation/overfall.py
	$(BIN)/python validation/collapses.py

bench: $(STAMP)
	$(BIN)/slidewave bench --json benchmarks/last_run.json

clean:
	rm -rf runs .pytest_cache
