# Two commands on a fresh machine: `make run` and `make test`. Each installs what it needs itself.
PY := .venv/bin/python
STAMP := .venv/.installed

.PHONY: run demo test lint bench setup clean

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh
	touch $(STAMP)

setup: $(STAMP)

## make run: mission control (server + built-in simulator + the bundled demo mission); prints the URL
run: $(STAMP)
	.venv/bin/genie serve --open

## make demo: the perception → BEV → plan pipeline on one real frame, as a PNG
demo: $(STAMP)
	.venv/bin/genie demo --out out/demo.png

## make test: lint + every test this machine can run (installs Chromium and PostgreSQL for their tests)
test: $(STAMP)
	bash scripts/test_deps.sh
	.venv/bin/ruff check .
	.venv/bin/ruff format --check .
	$(PY) -m pytest

lint: $(STAMP)
	.venv/bin/ruff check . && .venv/bin/ruff format --check .

bench: $(STAMP)
	.venv/bin/genie bench all --out out/bench
	.venv/bin/genie bench server --out out/bench

clean:
	rm -rf .venv out .pytest_cache .ruff_cache
