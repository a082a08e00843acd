# omnitrack: `make demo` and `make test` work on a fresh Debian 12 machine; both install
# what is missing first (apt packages, with sudo when not root).

CARGO ?= cargo
BIN := target/release/omnitrack
APT_PACKAGES := libopencv-dev libopencv-contrib-dev libopenblas0-pthread clang libclang-dev pkg-config ffmpeg python3-venv fonts-dejavu-core libavcodec-dev libavformat-dev libavdevice-dev libavutil-dev libswscale-dev cmake nasm chromium chromium-driver time
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
VENV := .venv-bench
PY := $(VENV)/bin/python

.PHONY: all deps build test demo demo-full bench bench-calib bench-track bench-console accuracy fmt clippy clean

all: build

## Install system packages that are missing (nothing when all are present).
deps:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi
	@command -v $(CARGO) >/dev/null || { echo "cargo not found: install Rust from https://rustup.rs"; exit 2; }

build: deps
	$(CARGO) build --release

## Formatting, lints, and all tests (optimised: rendering and image tests need it).
test: deps
	$(CARGO) fmt --check
	$(CARGO) clippy --release --all-targets -- -D warnings
	$(CARGO) test --release

## The whole pipeline on a simulated stand (about 6 minutes on 2 cores, 30 s once simulated).
demo: build
	$(BIN) demo --out out/demo

## The paper-scale 4K dataset (long).
demo-full: build
	$(BIN) demo --full --out out/demo-full

$(PY):
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q opencv-contrib-python numpy

## Calibration benchmark: omnitrack vs a plain opencv-contrib-python script, same images.
bench-calib: build $(PY)
	$(BIN) bench calib --python $(PY) --out out/bench-calib

## Tracking benchmark: decode-only vs omnitrack track vs a plain Python ArucoDetector loop.
bench-track: build $(PY)
	$(BIN) bench track --python $(PY) --out out/bench-track

## Console benchmark: the UVC camera's 4K MJPEG at 30 frames/s through `omnitrack serve`,
## preview off and on: frames tracked live, the preview's CPU cost.
bench-console: build
	$(BIN) bench console --out out/bench-console

bench: bench-calib bench-track bench-console

## docs/accuracy.md's accuracy and speed tables from the tests' and the
## benchmarks' own output: every test with its figures, the benchmarks, the demo and its
## stand's uncertainty map (docs/uncertainty_map.png) (~40 min).
accuracy: build $(PY)
	mkdir -p out
	$(CARGO) test --release -- --nocapture 2> out/accuracy-tests.log
	$(BIN) bench calib --python $(PY) --out out/bench-calib
	$(BIN) bench track --python $(PY) --out out/bench-track
	$(BIN) bench console --out out/bench-console
	$(BIN) demo --out out/demo
	$(BIN) uncertainty --camera out/demo/camera.yaml --ground out/demo/ground.yaml \
	    --robot out/demo/robot.toml --out docs/uncertainty_map.png --json out/demo-uncertainty.json
	python3 bench/accuracy.py --tests out/accuracy-tests.log \
	    --bench out/bench-calib/bench-calib.md out/bench-track/bench-track.md \
	    out/bench-console/bench-console.md \
	    --demo out/demo --uncertainty out/demo-uncertainty.json --out docs/accuracy.md

fmt:
	$(CARGO) fmt

clippy:
	$(CARGO) clippy --release --all-targets -- -D warnings

clean:
	rm -rf out $(VENV)
	$(CARGO) clean
