# Quick start: `make render` (set up, build, render a bundled scene), `make test` (the whole suite).
CARGO ?= cargo
OUT   ?= out
# `,denoise` when scripts/oidn.sh finds Intel Open Image Denoise (setup fetches it when it can),
# so that a machine without it still builds, renders and tests everything else.
DENOISE = $(shell ./scripts/oidn.sh --found && echo ,denoise)
NO_OIDN = ./scripts/oidn.sh --found || echo "make: Open Image Denoise not found: the feature denoise is left out (docs/guide/denoise.md)"

.PHONY: setup build render test test-embree test-rust test-rust-all test-python python test-slurm test-embree4 lint lint-rust scenes

setup:
	@./scripts/setup.sh

build: setup
	@$(NO_OIDN)
	$(CARGO) build --release --features obvhs$(DENOISE)

render: build
	@mkdir -p $(OUT)
	./target/release/embrace render scenes/studio.glb -o $(OUT)/studio.exr --png $(OUT)/studio.png \
		--width 640 --height 400 --spp 64
	@echo "wrote $(OUT)/studio.exr and $(OUT)/studio.png"

# Every feature in one binary (both backends run the cross-checks; denoise), then the pure-Rust
# build on its own: the render-level tests whose images depend on the backend (`make test-rust-all`
# runs its whole suite; its library is the same code, which make lint-rust lints, and
# CI's 30 minutes do not hold both suites twice). The Python module's tests run between the two,
# while target/debug/embrace is test-embree's binary.
test: setup test-embree test-python test-rust

test-embree:
	@$(NO_OIDN)
	$(CARGO) test --features obvhs$(DENOISE)

RUST_ONLY_TESTS = --test cli --test reference --test partial

test-rust:
	$(CARGO) test --no-default-features --features obvhs $(RUST_ONLY_TESTS)

test-rust-all:
	$(CARGO) test --no-default-features --features obvhs

# The Python module (python/, docs/guide/python.md) into the virtual environment that setup makes:
# a debug build with test-embree's features, so that the library it links is the one make test
# has already compiled. `maturin build --release` (in python/) makes the abi3 wheel.
VENV ?= target/python-venv
python:
	@test -x $(VENV)/bin/python || ./scripts/setup.sh
	cd python && VIRTUAL_ENV=$(abspath $(VENV)) PATH="$(abspath $(VENV))/bin:$$PATH" maturin develop --features obvhs$(DENOISE)
	@$(VENV)/bin/python -c "import embrace" || { echo "make python: the module does not import"; exit 1; }

# The module's tests (seconds) compare against target/debug/embrace as test-embree builds it, with
# the module's features (test-rust leaves the pure-Rust binary there, whose partials name another
# backend; EMBRACE_BIN=PATH picks another binary).
test-python: python
	$(VENV)/bin/python -m pytest -q python/tests

# Embree 4 (Debian trixie's libembree-dev) in a cached debootstrap chroot: the test suite, the
# linked library and a render byte-identical to this machine's Embree 3 one. Needs root (as a user:
# `sudo -E env PATH="$PATH" make test-embree4`).
test-embree4:
	EMBREE4_HOST_FEATURES=obvhs$(DENOISE) ./scripts/test-embree4.sh

# A real one-node Slurm cluster renders a 4-task job array of partial files and merges them
# (as root; installs slurm-wlm and munge when missing; skips only when slurmctld cannot start).
test-slurm:
	./scripts/test-slurm.sh

# Every target with every feature; `make lint-rust` adds the pure-Rust configuration's library and
# binary (it differs from the full one only in cfg(feature) code, which make test-rust compiles).
lint:
	$(CARGO) fmt --all -- --check
	@$(NO_OIDN)
	$(CARGO) clippy --all-targets --features obvhs$(DENOISE) -- -D warnings

lint-rust:
	$(CARGO) clippy --lib --bins --no-default-features --features obvhs -- -D warnings

scenes:
	$(CARGO) run --example make_scenes
