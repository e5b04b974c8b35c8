# The two set-up commands of the README: `make demo` and `make test`.
# Each creates the virtual environment on first use.
PYTHON ?= $(shell command -v python3.12 || command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test bench clean

$(BIN)/hephaestos: pyproject.toml
	$(PYTHON) -c 'import sys; assert (3, 11) <= sys.version_info[:2] <= (3, 12), "Python 3.11 or 3.12 is needed (durable_rules does not build on 3.13)"'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

demo: $(BIN)/hephaestos
	mkdir -p out
	$(BIN)/hephaestos detect samples/scene.png --out out/scene.d2d --overlay out/scene-lines.png

test: $(BIN)/hephaestos
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) out
