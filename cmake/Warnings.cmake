# Project-wide compile flags. Warnings are errors only in the developer/CI preset, so a user
# with a newer compiler is not stopped by a new warning.
add_library(sandcosim_flags INTERFACE)
target_compile_options(sandcosim_flags INTERFACE -Wall -Wextra -Wpedantic)
if(SANDCOSIM_WERROR)
  target_compile_options(sandcosim_flags INTERFACE -Werror)
endif()
if(SANDCOSIM_NATIVE AND NOT SANDCOSIM_SANITIZE)
  target_compile_options(sandcosim_flags INTERFACE $<$<CONFIG:Release,RelWithDebInfo>:-march=native>)
endif()
if(SANDCOSIM_FUZZ)
  # Coverage for libFuzzer in every library the targets link, and the sanitizers that turn a
  # silent memory error into a finding.
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SANDCOSIM_FUZZ needs clang (cmake --preset fuzz)")
  endif()
  target_compile_options(sandcosim_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(sandcosim_flags INTERFACE -fsanitize=address,undefined)
endif()
if(SANDCOSIM_SANITIZE)
  target_compile_options(sandcosim_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(sandcosim_flags INTERFACE -fsanitize=address,undefined)
endif()
