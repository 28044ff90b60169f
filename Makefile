# Two entry points (see README Quickstart): `make demo` and `make test`.
# Both create .venv on first use and install the project into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
ZIG_STAMP := $(VENV)/.zig

.PHONY: demo test clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@command -v $${CC:-cc} >/dev/null 2>&1 || { echo "no C compiler ($${CC:-cc}) on PATH: installing zig cc (ziglang)"; \
		$(BIN)/python -m pip install --quiet -e '.[zig]'; }
	touch $(STAMP)

# The tests also build with zig cc (tests/test_no_compiler.py), whatever compiler the machine has.
$(ZIG_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[zig]'
	touch $(ZIG_STAMP)

demo: $(STAMP)
	$(BIN)/cosim build
	$(BIN)/cosim run build/scenarios/paper_closed_loop.ssp --out out/paper_ltv --plot --overwrite

test: $(STAMP) $(ZIG_STAMP)
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) out
