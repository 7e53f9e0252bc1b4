# cleanpath: the two set-up commands are `make demo` and `make test` (see README.md).
# PRESET selects a CMakePresets.json preset: release (default), debug, asan.
PRESET ?= release
JOBS ?= $(shell nproc)
BUILD := build/$(PRESET)
DEMO_OUT ?= out/demo

.PHONY: all deps configure build demo test bench clean

all: build

deps:
	@scripts/install-deps

configure: deps
	@cmake --preset $(PRESET) > /dev/null

build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

demo: build
	@$(BUILD)/cleanpath demo -o $(DEMO_OUT)

test: build
	@ctest --preset $(PRESET) -j $(JOBS)

# Side-by-side benchmarks against PCL and Open3D (installs the peers; see BENCHMARK.md).
bench:
	@scripts/install-deps --peers
	@bench/peers/io
	@bench/peers/preprocess

clean:
	rm -rf build
