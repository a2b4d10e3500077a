# libFuzzer targets, one per decoder and parser (tests/fuzz/README.md). Built by the `fuzz`
# preset (clang, -fsanitize=fuzzer-no-link,address,undefined on every project library, so
# that the fuzzers see their coverage); run by scripts/fuzz.sh.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GAITD_FUZZ needs clang (libFuzzer): use the fuzz preset")
endif()

add_custom_target(fuzz-targets)

# gaitd_add_fuzzer(NAME LIBS libs...): the executable fuzz_NAME from fuzz_NAME.cpp.
function(gaitd_add_fuzzer name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS} gaitd::warnings)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE GAITD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(fuzz-targets fuzz_${name})
endfunction()

gaitd_add_fuzzer(native_can LIBS gaitd::proto)
gaitd_add_fuzzer(dbc LIBS gaitd::proto)
gaitd_add_fuzzer(can_signal_decoder LIBS gaitd::proto)
gaitd_add_fuzzer(native_uart LIBS gaitd::proto)
gaitd_add_fuzzer(xbus LIBS gaitd::proto)
gaitd_add_fuzzer(candump LIBS gaitd::proto)
gaitd_add_fuzzer(csv LIBS gaitd::drivers)
gaitd_add_fuzzer(lab_export LIBS gaitd::proto)
gaitd_add_fuzzer(client_protocol LIBS gaitd::proto)
gaitd_add_fuzzer(config LIBS gaitd::config)
gaitd_add_fuzzer(calibration LIBS gaitd::proto)
