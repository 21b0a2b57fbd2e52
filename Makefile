# tripfinger — the two set-up commands are `make simulate` and `make test`; each creates
# the virtual environment and installs what it needs by itself.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell sha256sum pyproject.toml | cut -c1-12)

.PHONY: simulate test test-slow derive equations docs docs-check check-generated bench bench-versus bench-hand venv clean mutants

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,derive]'
	rm -f $(VENV)/.installed-*
	touch $@

venv: $(STAMP)

simulate: $(STAMP)
	$(BIN)/tripfinger simulate --overwrite
	$(BIN)/tripfinger animate results/table1

# Two worker processes (pytest-xdist); `pytest -q` alone runs the same tests in one process.
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --durations=15

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m slow

derive: $(STAMP)
	$(BIN)/python -m derive

equations: $(STAMP)
	$(BIN)/python -m derive.printing

# Every number and figure of README.md and docs/ from runs (docs/numbers/*.json, docs/img/;
# about 5 min on 2 cores). `python -m docsgen --only SOURCE` re-runs one source; bench figures excepted.
docs: $(STAMP)
	$(BIN)/python -m docsgen

docs-check: $(STAMP)
	$(BIN)/python -m docsgen --check

bench: $(STAMP)
	$(BIN)/python bench/bench.py

# Side by side with another commit (make bench-versus REV=9dc4346): Table I 5 s and c_rhs.
bench-versus: $(STAMP)
	$(BIN)/python bench/versus.py --rev $(REV)

# A derived hand against the shipped model it describes (make bench-hand
# HAND=examples/hands/three_finger_format2.toml): Table I 5 s and the rhs in a C loop.
bench-hand: $(STAMP)
	$(BIN)/python bench/hand_versus.py --hand $(HAND)

clean:
	rm -rf $(VENV) build *.egg-info results

# Curated mutants (mutants/mutants.toml), each applied to a scratch copy; not part of `make test`.
mutants: $(STAMP)
	$(BIN)/python mutants/run.py
