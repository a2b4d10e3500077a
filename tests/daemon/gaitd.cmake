# gaitd as a process: simulated sensors in process, the socket, the store, signals, sd_notify;
# gaitctl against it.
gaitd_add_test(test_gaitd
  SOURCES test_gaitd.cpp
  LIBS gaitd::config gaitd::drivers gaitd::estimator gaitd::store nlohmann_json::nlohmann_json
  LABELS daemon)
add_dependencies(test_gaitd gaitd gaitctl gaitd-offline gaitd-sim)
target_compile_definitions(test_gaitd PRIVATE
  GAITD_EXE="$<TARGET_FILE:gaitd>" GAITCTL_EXE="$<TARGET_FILE:gaitctl>"
  GAITD_OFFLINE_EXE="$<TARGET_FILE:gaitd-offline>"
  GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>")

# gaitd on vcan (two feet on one bus, the link taken down and up): runs inside User-Mode
# Linux through tests/vcan/run-vcan-test.sh (tests/drivers/can.cmake).
add_executable(test_gaitd_vcan test_gaitd_vcan.cpp)
target_link_libraries(test_gaitd_vcan PRIVATE gaitd::drivers nlohmann_json::nlohmann_json
                                              GTest::gtest GTest::gtest_main gaitd::warnings)
target_compile_definitions(test_gaitd_vcan PRIVATE
  GAITD_EXE="$<TARGET_FILE:gaitd>" GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>"
  GAITD_OFFLINE_EXE="$<TARGET_FILE:gaitd-offline>")
add_dependencies(test_gaitd_vcan gaitd gaitd-sim gaitd-offline)
gaitd_add_vcan_test(vcan.gaitd test_gaitd_vcan)
add_dependencies(vcan-tests test_gaitd_vcan)
