# Two entry points for a fresh clone (see README): `make main` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup main test bench images
setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

main: setup
	$(BIN)/uvms-cosim run paper --out results/paper
	$(BIN)/uvms-cosim plot results/paper

test: setup
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/python benchmarks/bench_dynamics.py

images: setup  # the README's pictures (docs/img/)
	$(BIN)/uvms-cosim vehicle draw aiauv -o docs/img/aiauv.png
	$(BIN)/uvms-cosim simulate paper --out results/images-paper
	$(BIN)/uvms-cosim animate results/images-paper --still 20 -o docs/img/motion-frame.png
