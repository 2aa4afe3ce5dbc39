# One command sets everything up and runs the main job (`make paper`); one sets
# everything up and runs the tests (`make test`). Needs Python 3.11+ on PATH as python3
# (or PYTHON=/path/to/python3.11).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: setup test paper figures league lint bench clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[test,ray,rl]'
	@touch $@

test: setup
	$(BIN)/python -m pytest -q

paper: setup
	$(BIN)/auv-mj compare scenarios/paper_nominal.yaml --out runs/paper_nominal

# The README's figure: the paper's 60 s nominal comparison, e/eta of every controller.
figures: setup
	$(BIN)/auv-mj compare scenarios/paper_nominal.yaml --out runs/paper_nominal --quiet --plot
	cp runs/paper_nominal/figures/normalised_error.png docs/figures/paper_nominal_normalised_error.png

league: setup
	$(BIN)/auv-mj league scenarios/league --tune-trials 30 --tune-seeds 1000 --seeds 0:20 --out runs/league

lint: setup
	$(BIN)/ruff check .

bench: setup
	$(BIN)/python bench/fidelity.py
	$(BIN)/python bench/bench_loop.py
	$(BIN)/python bench/bench_recording.py

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
