# The MCAP reader fuzz target. NIRTRACK_FUZZ=ON (with clang; tools/fuzz_mcap.sh)
# builds it for libFuzzer with ASan and UBSan; the normal build runs the same
# code over the committed corpus as a unit test.
if(NIRTRACK_FUZZ)
  add_executable(fuzz_mcap fuzz_mcap.cpp)
  target_compile_definitions(fuzz_mcap PRIVATE NIRTRACK_LIBFUZZER)
  target_compile_options(fuzz_mcap PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_mcap PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_mcap PRIVATE nirtrack_record)
endif()
