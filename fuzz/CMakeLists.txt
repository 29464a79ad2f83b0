# libFuzzer targets for everything adpro parses from outside (docs/reliability.md, "Fuzzing").
# Configured by the `fuzz` preset only: clang, ASan + UBSan on every library, coverage
# instrumentation (-fsanitize=fuzzer-no-link) everywhere and libFuzzer's main linked into the
# targets. `bash scripts/fuzz` builds them, writes the seed corpora and runs each target.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "ADPRO_BUILD_FUZZERS needs clang with libFuzzer: use `cmake --preset fuzz`")
endif()

# Clang 14's __builtin_cpu_supports knows no x86-64 level names ("x86-64-v3"), which the
# predictor's run-time ISA choice uses (GCC's). The fuzz build runs the baseline kernels only:
# nothing the fuzzers parse depends on the dense kernels.
set_source_files_properties(${PROJECT_SOURCE_DIR}/core/src/predictor/dense.cc
  DIRECTORY ${PROJECT_SOURCE_DIR}/core
  PROPERTIES COMPILE_OPTIONS "-D__builtin_cpu_supports(level)=0")

add_custom_target(adpro_fuzzers)

function(adpro_add_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE
    ADPRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  adpro_set_warnings(${name})
  add_dependencies(adpro_fuzzers ${name})
endfunction()

# CDR deserialization of each wire type through CheckedType (what every reader registers).
foreach(type DenoiseRequest DenoiseReply ServerStatus ModelControlRequest ModelControlReply)
  string(REGEX REPLACE "([a-z])([A-Z])" "\\1_\\2" snake ${type})
  string(TOLOWER ${snake} snake)
  adpro_add_fuzzer(fuzz_cdr_${snake} cdr_fuzzer.cc adpro::wire)
  target_compile_definitions(fuzz_cdr_${snake} PRIVATE ADPRO_FUZZ_TYPE=${type})
endforeach()

adpro_add_fuzzer(fuzz_rtps_message rtps_message_fuzzer.cc adpro::wire)
adpro_add_fuzzer(fuzz_wire_conversion wire_conversion_fuzzer.cc adpro_server_lib)
adpro_add_fuzzer(fuzz_server_config server_config_fuzzer.cc adpro_server_lib)
adpro_add_fuzzer(fuzz_pcd pcd_fuzzer.cc adpro::core ${PCL_COMMON_LIBRARIES})
target_include_directories(fuzz_pcd SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
adpro_add_fuzzer(fuzz_safetensors safetensors_fuzzer.cc adpro::safetensors)
adpro_add_fuzzer(fuzz_predictor_config predictor_config_fuzzer.cc adpro::predictor)

# The seed generator: real samples of every wire type (place-twin episodes, replies, status,
# model control) serialized, and real RTPS datagrams recorded from two participants talking.
add_executable(adpro-fuzz-seeds make_seeds.cc)
target_link_libraries(adpro-fuzz-seeds PRIVATE adpro_client_tools adpro_server_lib)
target_compile_definitions(adpro-fuzz-seeds PRIVATE ADPRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
adpro_set_warnings(adpro-fuzz-seeds)
add_dependencies(adpro_fuzzers adpro-fuzz-seeds)
