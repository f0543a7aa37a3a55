# The two commands of the README. Both install what is missing, configure and build.
#   make run    runs the default case (cases/README.md says which)
#   make test   runs the whole test suite through ctest
PRESET ?= release
JOBS ?= $(shell nproc)
DEFAULT_CASE ?= cases/radial_well/case.toml
BUILD_DIR := build

.PHONY: deps configure build run test format format-check bench clean

deps:
	@scripts/install-deps

configure: deps
	@cmake --preset $(PRESET) -Wno-dev >/dev/null

build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

run: build
	$(BUILD_DIR)/bin/cosim run $(DEFAULT_CASE) --out out/$(notdir $(patsubst %/,%,$(dir $(DEFAULT_CASE))))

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
