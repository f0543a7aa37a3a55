# The two commands of the README. Both install what is missing, configure and build.
#   make run    runs the default case (cases/README.md says which)
#   make test   runs the whole test suite through ctest
SHELL := /bin/bash
PRESET ?= release
JOBS ?= $(shell nproc)
DEFAULT_CASE ?= cases/sand_production/case.toml
# The report after the run (summary, pictures, animation); REPORT= skips it for other cases.
REPORT ?= /usr/bin/python3 scripts/sand_report.py --animation
RUN_OUT = out/$(notdir $(patsubst %/,%,$(dir $(DEFAULT_CASE))))
BUILD_DIR := $(if $(filter release,$(PRESET)),build,build-$(PRESET))

.PHONY: deps configure build run test ci-builds tidy format format-check bench clean

deps:
	@scripts/install-deps

# Configured once; afterwards the generated build system re-runs CMake itself whenever a
# CMakeLists.txt changes, so only a changed preset file calls for a new configure here.
configure: deps $(BUILD_DIR)/CMakeCache.txt

$(BUILD_DIR)/CMakeCache.txt: CMakePresets.json
	@cmake --preset $(PRESET) -Wno-dev >/dev/null
	@touch $@

build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

run: build
	$(BUILD_DIR)/bin/cosim run $(DEFAULT_CASE) --out $(RUN_OUT) --quiet
	$(if $(REPORT),$(REPORT) $(RUN_OUT))

# The set-up installs everything, so no test has a reason to skip here: a skip fails the target
# (SANDCOSIM_NO_SKIP=1 makes a unittest file that skipped fail, and any test ctest reports as
# skipped fails it below).
test: build
	@set -o pipefail; SANDCOSIM_NO_SKIP=1 ctest --preset $(PRESET) -j $(JOBS) 2>&1 | tee $(BUILD_DIR)/ctest.log
	@if grep -q '(Skipped)' $(BUILD_DIR)/ctest.log; then \
	  echo "make test: tests were skipped (listed above); everything they need is installed here"; \
	  exit 1; fi

# CI's other builds (.ci/run, after make test): the dev preset builds everything with warnings
# as errors, clang-tidy runs the checks of .clang-tidy on its compile commands (make tidy), and
# the asan preset (ASan + UBSan, Debug) builds and runs the unit and protocol tests. unit.dem_map_cost_test bounds an optimised build's mapping time, which a
# sanitizer build does not have, so it runs in make test only.
ci-builds: deps
	@cmake --preset dev -Wno-dev >/dev/null
	@cmake --build --preset dev -j $(JOBS)
	@$(MAKE) --no-print-directory tidy
	@cmake --preset asan -Wno-dev >/dev/null
	@cmake --build --preset asan -j $(JOBS)
	@ctest --preset asan -L 'unit|protocol' -E 'dem_map_cost' -j $(JOBS)

# The sources of the three components, their programs, tests, benchmarks and examples (not the
# fuzz targets, which build with clang in their own preset); any finding fails. The dev build's
# compile commands are GCC's: clang-tidy is told to ignore GCC-only warning options.
TIDY_FILES = '/(dem_solver|flow_solver|coupler|tests|bench|examples)/.*\.cpp$$'
tidy: deps
	@test -f build-dev/compile_commands.json || cmake --preset dev -Wno-dev >/dev/null
	@run-clang-tidy -p build-dev -quiet -j $(JOBS) -extra-arg=-Wno-unknown-warning-option $(TIDY_FILES) > build-dev/tidy.log 2>&1 \
	  || { grep -E 'warning:|error:' build-dev/tidy.log | sort -u; echo "make tidy: findings above"; exit 1; }
	@echo "make tidy: no findings"

format:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

format-check:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format --dry-run --Werror

bench: build
	bench/run_all

clean:
	rm -rf build build-dev build-asan
