PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install demo test bench golden clean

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

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m compileall -q nprcli  # byte-compiled once, even where PYTHONDONTWRITEBYTECODE is set
	$(BIN)/python -m bench.run

clean:
	rm -rf $(VENV) samples/out
