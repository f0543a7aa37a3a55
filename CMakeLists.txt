cmake_minimum_required(VERSION 3.25)
project(sandcosim VERSION 0.1.0 LANGUAGES C CXX)

# sandcosim: a 2-D DEM of bonded sand and a Darcy flow model, run as separate processes
# that exchange porosity and pressure through the coupling protocol in coupler/PROTOCOL.md.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every executable (solvers, cosim, test doubles, tests) lands in build/bin, so cosim finds
# the participants it starts beside itself.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(SANDCOSIM_WERROR "Treat warnings as errors (developer / CI preset)" OFF)
option(SANDCOSIM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(SANDCOSIM_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(SANDCOSIM_TESTS "Build the test suite" ON)
option(SANDCOSIM_BENCH "Build the benchmarks" ON)
option(SANDCOSIM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; preset fuzz)" OFF)

include(cmake/Dependencies.cmake)
include(cmake/Warnings.cmake)

add_subdirectory(coupler)
add_subdirectory(flow_solver)
add_subdirectory(dem_solver)
add_subdirectory(examples)

if(SANDCOSIM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SANDCOSIM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(SANDCOSIM_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
