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

# The suite under AddressSanitizer + UndefinedBehaviorSanitizer (the asan preset: clang,
# build/asan; the same build holds the libFuzzer targets), less ASAN_SKIP: end-to-end accuracy,
# determinism and signal-timing tests of 10-40 s each in release (5x that under ASan) whose code
# paths lighter tests run under ASan too (PlanCli, PlanOutputs.Forced..., UnscannedCli.Skip...,
# GateJointStep.TiltedHead..., PlanOffThePart, the plan/segment/align unit tests; PlaceCli for robot.test_placement), and the
# viewer's browser test (JavaScript: nothing for ASan to see), robot.test_cell (four 150 k point
# cells, 4 min under ASan; robot.Turntable runs the same paths on a small scan), and three CLI
# equivalence tests that plan twice and compare (Console.DemoStreams..., Cli.PlanAxis...,
# Outputs.PlanJsonCompact...: the console and plan CLI tests run those paths under ASan). They all run in `make test`.
# `make test-asan ASAN_SKIP=` runs everything (about 15 min on 2 cores). No `$` anchors in the list:
# make expands `$|` (and a trailing `$`) when the recipe uses it, which broke the regex.
ASAN_SKIP ?= ^cli\.Demo\.(Writes|Same|Plans|Failing)|^align\.AlignFormula\.|^align\.AlignSynth\.|^align\.AlignReal\.|^align\.AlignOutput\.SameRim|^verify\.Shapes/TrueCoverage\.|^verify\.DenseScans\.|^cli\.PlanOutputs\.(ADialect|ARefused|ProgramHeaders)|^reliability\.AtomicOutputs\.(PlanInterrupted|DemoInterrupted)|^reliability\.OutputSets\.DemoInterrupted|^cli\.UnscannedCli\.Refuse|^cli\.CompareLayeringCli\.|^reliability\.OutputSets\.(AWriteError|ASecondConcurrent)|^verify\.GateJointStep\.TheSameCellWithTooFew|^cli\.PlanCli\.ACalibrationOverTheRms|^robot\.test_placement|^report\.browser|^cli\.Outputs\.TheReportOfAMillionPoint|^robot\.test_cell|^cli\.Console\.DemoStreams|^cli\.Cli\.PlanAxisIsTheJobsAlignAxis|^cli\.Outputs\.PlanJsonCompactByDefault
asan-build:
	@scripts/install-deps --asan
	@cmake --preset asan > /dev/null
	@cmake --build --preset asan -j $(JOBS)

test-asan: asan-build
	@ctest --preset asan -j $(JOBS) $(if $(ASAN_SKIP),-E '$(ASAN_SKIP)')

# Each libFuzzer target for FUZZ_SECONDS (build/asan; see DEVELOPERS.md, fuzzing).
FUZZ_SECONDS ?= 30
fuzz-smoke: asan-build
	@scripts/fuzz-smoke $(FUZZ_SECONDS)

# Side-by-side benchmarks against PCL and Open3D (installs the peers; see BENCHMARK.md).
bench:
	@scripts/install-deps --peers
	@bench/peers/io
	@bench/peers/preprocess
	@bench/peers/wholeplan

clean:
	rm -rf build
