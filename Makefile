# fiberflow: the two Quick-start targets (see README) and their pieces.
#
#   make demo   set everything up (venv, pip packages, Rust build of the Python package) and run
#               the hair-in-current scene, writing VTK, USD, MP4 and NPZ outputs to runs/
#   make test   Rust: fmt --check, clippy -D warnings, cargo doc -D warnings, every cargo test in
#               release; then the Python package's clippy, ruff, mypy, the wheel and the Python
#               tests (pytest, the wheel's install test included)
.PHONY: demo test test-rust test-py lint-py lint-py-crate setup-system setup-py build-py wheel bench clean-py

PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
VENV_ABS := $(abspath $(VENV))
REQS := python/requirements-dev.txt
# The viewer's own lists, picked up when present (python/fiberflow/viewer/ is the viewer's).
VIEWER_REQS := $(wildcard python/fiberflow/viewer/requirements.txt)
VIEWER_SETUP := $(wildcard python/fiberflow/viewer/setup_browser.sh)
STAMP := $(VENV)/.fiberflow-requirements.stamp
DEMO_SCENE ?= hair-in-current
WHEEL_DIR := target/wheels

demo: build-py
	$(VPY) -m fiberflow run $(DEMO_SCENE) --overwrite

test: test-rust test-py

test-rust:
	cargo fmt --all --check
	cargo clippy --release --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps
	cargo test --release

# The wheel's test (python/tests/test_wheel.py) installs the wheel `make wheel` just built.
test-py: build-py lint-py-crate lint-py wheel
	FIBERFLOW_WHEEL="$$(ls $(WHEEL_DIR)/fiberflow-*.whl)" $(VPY) -m pytest -q python/tests

# ruff and mypy (configured in pyproject.toml): everything under python/ with the venv's Python,
# and the package once more as Python 3.10, the oldest it supports.
lint-py: setup-py
	$(VPY) -m ruff check python
	$(VPY) -m mypy python
	$(VPY) -m mypy --python-version 3.10 python/fiberflow

# The PyO3 crate is not a default workspace member (it needs a Python interpreter): lint it here.
lint-py-crate: setup-py
	PYO3_PYTHON=$(VENV_ABS)/bin/python cargo clippy --release -p fiberflow-py --no-deps -- -D warnings

# Hook for system packages the tests need (the viewer's apt chromium, ParaView's pvpython): extend this target.
setup-system:
	bash python/tests/setup_paraview.sh
ifneq ($(VIEWER_SETUP),)
	bash $(VIEWER_SETUP)
else
	@true
endif

# The virtual environment with every Python package of $(REQS) and the viewer's list.
# Re-installed when either file changes.
setup-py: setup-system $(STAMP)

$(STAMP): $(REQS) $(VIEWER_REQS)
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -r $(REQS) $(foreach r,$(VIEWER_REQS),-r $(r))
	touch $@

# Build the Rust extension (the dist profile) and install the package into the venv in editable mode.
build-py: setup-py
	VIRTUAL_ENV=$(VENV_ABS) PATH="$(VENV_ABS)/bin:$$PATH" $(VENV)/bin/maturin develop --profile dist -q

# The binary wheel in $(WHEEL_DIR): one abi3 manylinux wheel with the gallery inside (the dist
# profile, as build-py, so cargo has nothing left to compile after it).
wheel: setup-py
	rm -f $(WHEEL_DIR)/fiberflow-*.whl
	VIRTUAL_ENV=$(VENV_ABS) PATH="$(VENV_ABS)/bin:$$PATH" $(VENV)/bin/maturin build --profile dist -q --out $(WHEEL_DIR) -i $(VPY)

bench:
	cargo bench -p fiberflow-core --bench fluid

clean-py:
	rm -rf $(VENV) python/fiberflow/_core*.so
