# cleanpath: the two set-up commands are `make demo` and `make test` (see README.md).
# PRESET selects a CMakePresets.json preset: release (default), debug, asan.
PRESET ?= release
JOBS ?= $(shell nproc)
BUILD := build/$(PRESET)
DEMO_OUT ?= out/demo

.PHONY: all deps configure build demo test asan-build test-asan fuzz-smoke bench clean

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

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer (the asan preset: clang,
# build/asan; the same build holds the libFuzzer targets).
asan-build:
	@scripts/install-deps --asan
	@cmake --preset asan > /dev/null
	@cmake --build --preset asan -j $(JOBS)

test-asan: asan-build
	@ctest --preset asan -j $(JOBS)

# Each libFuzzer target for FUZZ_SECONDS (build/asan; see DEVELOPERS.md, fuzzing).
FUZZ_SECONDS ?= 30
fuzz-smoke: asan-build
	@scripts/fuzz-smoke $(FUZZ_SECONDS)

# Side-by-side benchmarks against PCL and Open3D (installs the peers; see BENCHMARK.md).
bench:
	@scripts/install-deps --peers
	@bench/peers/io
	@bench/peers/preprocess

clean:
	rm -rf build
