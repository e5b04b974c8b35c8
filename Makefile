# The two set-up commands of the README: `make demo` and `make test`.
# Each creates the virtual environment on first use.
# The first interpreter that runs and is 3.11 or 3.12 (durable_rules does not build on 3.13).
PYTHON ?= $(shell for p in python3.12 python3.11 python3; do $$p -c 'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 12))' 2>/dev/null && { echo $$p; break; }; done)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test bench clean

$(BIN)/hephaestos: pyproject.toml
	@test -n "$(PYTHON)" || { echo "Python 3.11 or 3.12 is needed (durable_rules does not build on 3.13)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

demo: $(BIN)/hephaestos
	mkdir -p out
	$(BIN)/hephaestos detect samples/scene.png --out out/scene.d2d --overlay out/scene-lines.png
	$(BIN)/hephaestos enhance samples/scene.png --out out/scene.enhanced.json --overlay out/scene-enhanced.png
	$(BIN)/hephaestos enhance out/scene.d2d --out out/scene.enhanced.dxf
	$(BIN)/hephaestos db --db out/domain.sqlite init
	$(BIN)/hephaestos hypotheses samples/workpiece-stiff.png --workpiece WP-STIFF --camera thesis-mx \
		--pose top-down-1m --db out/domain.sqlite --out out/workpiece.hypotheses.json --overlay out/workpiece-hypotheses.png \
		--dxf out/workpiece.seams.dxf
	$(BIN)/hephaestos hypotheses samples/pothole.png --potholes --camera bearcat-pothole --pose bearcat-4ft-12ft \
		--db out/domain.sqlite --out out/pothole.json --overlay out/pothole.png
	$(BIN)/hephaestos reconstruct samples/sequence-stiff/frame-*.png --camera thesis-mx --trajectory sweep-xy-1m \
		--workpiece WP-STIFF --db out/domain.sqlite --out out/sequence.lines3d.json --dxf out/sequence.seams3d.dxf
	@echo "Written: $$(ls out | tr '\n' ' ')"

test: $(BIN)/hephaestos
	$(BIN)/python -m pytest -q
	$(BIN)/hephaestos test --coverage

clean:
	rm -rf $(VENV) out
