# tests/fuzz: libFuzzer targets (coverage-guided, under ASan + UBSan), built by the fuzz preset
# only. bench/fuzz/run.py builds them, makes the seed corpora and runs each.
foreach(target fuzz_codec fuzz_case fuzz_msh)
  add_executable(${target} ${target}.cpp)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_codec PRIVATE sandcosim_protocol sandcosim_flags)
target_link_libraries(fuzz_case PRIVATE sandcosim_case sandcosim_flags)
target_link_libraries(fuzz_msh PRIVATE sandcosim_flow sandcosim_flags)
