# The two commands of the README. Both install what is missing, configure and build.
#   make run    runs the default case (cases/README.md says which)
#   make test   runs the whole test suite through ctest
PRESET ?= release
JOBS ?= $(shell nproc)
DEFAULT_CASE ?= cases/sand_production/case.toml
# The report after the run (summary, pictures, animation); REPORT= skips it for other cases.
REPORT ?= /usr/bin/python3 scripts/sand_report.py --animation
RUN_OUT = out/$(notdir $(patsubst %/,%,$(dir $(DEFAULT_CASE))))
BUILD_DIR := $(if $(filter release,$(PRESET)),build,build-$(PRESET))

.PHONY: deps configure build run test format format-check bench clean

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

test: build
	ctest --preset $(PRESET) -j $(JOBS)

format:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

format-check:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format --dry-run --Werror

bench: build
	bench/run_all

clean:
	rm -rf build build-dev build-asan
