# One task runner for people and CI (.ci/run calls `make test`).
# Python work happens in .venv/, created on demand.

PYTHON ?= python3
VENV   ?= .venv
VPY    := $(VENV)/bin/python
CARGO  ?= cargo
EXAMPLE := examples/aerial/project.toml

.PHONY: example test lint rust-test python-test venv stubtest clean

## Run the main job on the bundled example.
## Release build: the main job at full speed, and the same build as the
## README's `cargo run --release` (no second build).
example:
	@echo "make example: building colinear in release first (a fresh clone's first build takes several minutes)"
	$(CARGO) run --release -p colinear-cli -- adjust $(EXAMPLE)

## The whole test suite: formatting, lints, Rust tests, Python tests.
test: lint rust-test python-test

lint:
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

rust-test:
	$(CARGO) test --workspace

$(VPY):
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet "maturin>=1.9.4,<2" numpy pytest mypy pandas pyarrow hypothesis jsonschema pycolmap "dask[dataframe]" distributed pyproj

venv: $(VPY)

## Builds the extension in the dev profile (shares target/ with cargo test),
## installs it into .venv, runs pytest and checks the stubs.
python-test: $(VPY)
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH \
		$(VENV)/bin/maturin develop --quiet --profile dev
	$(VPY) -m pytest -q
	$(MAKE) stubtest

stubtest: $(VPY)
	$(VPY) -m mypy.stubtest colinear._native
	$(VPY) -m mypy --strict bindings/python/python/colinear

clean:
	$(CARGO) clean
	rm -rf $(VENV)
