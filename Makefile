# Two commands do all the set-up on a fresh machine (Python >= 3.10 with venv):
#   make report   - create .venv, install, build every FMU, run every scenario with every controller, write the report
#   make test     - create .venv, install, run the linter and the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out
FMUS   ?= build/fmus

.PHONY: report test install benchmark clean

$(BIN)/cosim: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(BIN)/cosim

install: $(BIN)/cosim

# compare runs the native FMUs (built into build/native) when a C compiler is there, else the pythonfmu ones
report: install
	$(BIN)/cosim build --out $(FMUS)
	$(BIN)/cosim validate --fmu-dir $(FMUS)
	$(BIN)/cosim compare --out $(OUT)
	if [ -f build/native/manifest.json ]; then $(BIN)/cosim validate --native; fi

test: install
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 -q

benchmark: install
	$(BIN)/python benchmarks/realtime_factor.py --fmu-dir $(FMUS)

clean:
	rm -rf build $(OUT) .pytest_cache
