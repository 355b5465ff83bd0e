PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install demo test bench fuzz clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	$(BIN)/python -m compileall -q nprcli
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p samples/out
	$(BIN)/npr render samples/spot.obj -o samples/out/spot.svg -o samples/out/spot.png --style pencil --view 120,15
	@echo "wrote samples/out/spot.svg and samples/out/spot.png"

# ruff, pytest and the wheel check (.ci/wheel_check.sh, beside pytest on the second core) all
# run; the target fails if any of them fails.
test: $(STAMP)
	@status=0; log=$$(mktemp); \
	bash .ci/wheel_check.sh $(BIN)/python > $$log 2>&1 & wheel=$$!; \
	trap 'kill $$wheel 2>/dev/null; rm -f $$log' INT TERM; \
	echo "ruff check ."; $(BIN)/ruff check . || status=1; \
	echo "pytest -q"; $(BIN)/python -m pytest -q || status=1; \
	wait $$wheel || status=1; cat $$log; rm -f $$log; \
	exit $$status

bench: $(STAMP)
	$(BIN)/python -m compileall -q nprcli  # byte-compiled once, even where PYTHONDONTWRITEBYTECODE is set
	$(BIN)/python -m bench.run

# Random and mutated readers' bytes, styles and flags through the CLI (never part of make test):
# 10,000 cases, seed 0; FUZZ="--seed 7 --cases 50000" for other runs, --case N for one again.
fuzz: $(STAMP)
	$(BIN)/python tests/fuzz/run_fuzz.py $(FUZZ)

# The drawings tests/test_golden.py compares fresh renders with (see tests/golden/make_goldens.py):
# run after an intended change to what npr draws, and commit tests/golden/.
.PHONY: golden
golden: $(STAMP)
	$(BIN)/python tests/golden/make_goldens.py

clean:
	rm -rf $(VENV) samples/out
