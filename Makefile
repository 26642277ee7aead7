# autograsp: `make demo` runs the pipeline on the embedded default data; `make test` runs the tests
# (all of them: the README's and CI's command); `make test-fast` leaves out those marked slow (pybullet,
# training, DVC runs, CLI subprocesses, anything of a second or more) for the edit-test loop, on WORKERS
# pytest-xdist workers: the tests marked `torch` share one worker (the other never imports torch, about 8 s
# of CPU: tests/lazy.py), the rest go to whichever worker is free. It keeps Python's bytecode caches even
# where PYTHONDONTWRITEBYTECODE is set (pytest would rewrite every test module again: 3 s a run).
# `make test-fast WORKERS=0` runs it in one process.
SHELL := /bin/bash
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export DVC_NO_ANALYTICS := 1
export PYTHONHASHSEED := 0

.PHONY: venv demo demo-mixed recipe lint test test-fast bench clean-data test-browser rrd

$(STAMP): pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install "torch==2.14.1" "torchvision==0.29.1"
	$(BIN)/pip install -c constraints.txt -e ".[test,viz]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro

# A recipe (recipes/R.txt: `dvc exp run -S` overrides, one a line) as a DVC experiment named R in a temporary
# workspace (main's outputs stay the default's), saved to docs/results/R/ and printed as its row of the results
# table (tools/results.py). R=default is `dvc repro` in the workspace. More overrides: S="seed=1 train.seed=1".
# A second run of a name needs `dvc exp remove R` first (DVC keeps one experiment of a name).
R ?= default
S ?=
NAME ?= $(R)
RECIPE = $(shell grep -v '^[[:space:]]*\(#\|$$\)' recipes/$(R).txt 2>/dev/null)
recipe: $(STAMP)
	@test -f recipes/$(R).txt || { echo "recipes/$(R).txt: no such recipe (ls recipes/)"; exit 2; }
ifeq ($(R),default)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro $(if $(S),$(error R=default takes no S: use params.yaml))
else
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc exp run --temp -n $(NAME) $(foreach o,$(RECIPE) $(S),-S '$(o)')
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python tools/results.py save $(NAME) $(R) $(NAME) $(S)
endif
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python tools/results.py

# The mixed-pile detector for real cameras (recipes/mixed-real.txt), then zero-shot on the real frames of
# ../shared/realdata with the settings it carries (the bench says so and exits 0 where they are absent).
demo-mixed: $(STAMP)
	$(MAKE) recipe R=mixed-real
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python bench/realframes.py mixed-real 0

# ruff: the lint rules and the format of pyproject.toml's [tool.ruff] (CI runs it before the tests)
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: $(STAMP)
	$(BIN)/python -m pytest -q

WORKERS ?= 2
test-fast: $(STAMP)
	env -u PYTHONDONTWRITEBYTECODE $(BIN)/python -m pytest -q -m 'not slow' -n $(WORKERS) --dist loadgroup

# The review page in headless Chromium (tests/test_review.py; its browser test skips without these).
test-browser: $(STAMP)
	@if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then \
		apt-get update && apt-get install -y chromium chromium-driver; fi
	$(BIN)/pip install 'selenium>=4.20'
	$(BIN)/python -m pytest -q tests/test_review.py

bench: $(STAMP)
	$(BIN)/python bench/simulate.py
	$(BIN)/python bench/label.py

# The default run's recordings, masks, labels (by QA verdict) and 3-D grasps as a Rerun file: `rerun
# reports/labels.rrd` opens it (README "Review"; `autograsp export rerun`, the viz extra). A make target, not a
# DVC stage: rerun writes new row ids, so other bytes, for the same content on every run (dvc.lock's hash would
# change with each `dvc repro`), it is about 120 MB, and it is a view for people that no stage reads.
rrd: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro qa
	$(BIN)/autograsp export rerun --out reports/labels.rrd
