# SocketCAN transport tests (docs/testing-vcan.md).
#
# 1. Host-side unit tests that need no CAN interface (filters, error classes, backoff, a
#    missing interface reported and retried): ordinary tests, ASan + UBSan in CI.
gaitd_add_test(test_drivers_socketcan
  SOURCES ${PROJECT_SOURCE_DIR}/tests/vcan/test_socketcan_host.cpp
  LIBS gaitd::drivers
  LABELS drivers can)

# 2. Real vcan tests. They must not be discovered or run on the host (gtest_discover_tests
#    would run them there, where socket(PF_CAN) fails): one ctest test runs the whole binary
#    through tests/vcan/run-vcan-test.sh, natively when the kernel has vcan, otherwise inside
#    User-Mode Linux.
#
#    AddressSanitizer cannot run inside UML (the guest's user address space ends at 512 GiB,
#    below ASan's fixed shadow at 0x7fff8000..0x10007fff7fff; LeakSanitizer's allocator at
#    0x600000000000 fails the same way). So the vcan tests are registered only in builds
#    without ASan: scripts/test.sh runs them from the ci-vcan preset (UBSan and libstdc++
#    assertions), after the ASan + UBSan build has run everything else, the same driver code
#    included (the host-side tests above).
# gaitd_add_vcan_test(NAME TARGET [ARGS...]): runs TARGET (a GoogleTest binary) on vcan, with
# ARGS (a --gtest_filter, say) after its own.
function(gaitd_add_vcan_test name target)
  if(GAITD_ASAN)
    return()
  endif()
  add_test(NAME ${name}
           COMMAND ${PROJECT_SOURCE_DIR}/tests/vcan/run-vcan-test.sh $<TARGET_FILE:${target}>
                   --gtest_color=no ${ARGN})
  # One guest at a time: guests that share two cores slow each other's clocks and timers.
  set_tests_properties(${name} PROPERTIES LABELS vcan TIMEOUT 200 RUN_SERIAL ON ENVIRONMENT
    "GAITD_VCAN_WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/vcan-runs;GAITD_VCAN_TIMEOUT=150")
endfunction()

add_executable(test_socketcan_vcan ${PROJECT_SOURCE_DIR}/tests/vcan/test_socketcan_vcan.cpp)
target_link_libraries(test_socketcan_vcan PRIVATE
  gaitd::drivers GTest::gtest GTest::gtest_main gaitd::warnings)
gaitd_add_vcan_test(vcan.socketcan test_socketcan_vcan)
if(NOT GAITD_ASAN)
  add_test(NAME vcan.harness COMMAND ${PROJECT_SOURCE_DIR}/tests/vcan/selftest-harness.sh)
  set_tests_properties(vcan.harness PROPERTIES LABELS vcan TIMEOUT 180 ENVIRONMENT
    "GAITD_VCAN_WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/vcan-runs;GAITD_VCAN_TIMEOUT=150")
else()
  message(STATUS "vcan tests: not in this build (ASan cannot run inside User-Mode Linux); "
                 "they run from the ci-vcan preset")
endif()

# Everything the vcan tests need, for `cmake --build --preset ci-vcan --target vcan-tests`.
add_custom_target(vcan-tests DEPENDS test_socketcan_vcan)
