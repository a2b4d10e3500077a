# tests for daemon/
find_package(nlohmann_json 3.11 REQUIRED)

# The pieces of gaitd-offline, in process.
gaitd_add_test(test_offline_core
  SOURCES test_offline_core.cpp
  LIBS gaitd::offline_core nlohmann_json::nlohmann_json
  LABELS daemon)

# gaitd-offline as a process.
gaitd_add_test(test_gaitd_offline
  SOURCES test_gaitd_offline.cpp
  LIBS gaitd::estimator nlohmann_json::nlohmann_json
  LABELS daemon)
add_dependencies(test_gaitd_offline gaitd-offline gaitd-sim)
target_compile_definitions(test_gaitd_offline PRIVATE
  GAITD_OFFLINE_EXE="$<TARGET_FILE:gaitd-offline>" GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>")

# gaitd-sim over a pseudo-terminal into the serial driver, the decoders and the estimator.
gaitd_add_test(test_sim_uart
  SOURCES test_sim_uart.cpp
  LIBS gaitd::drivers gaitd::proto gaitd::estimator
  LABELS daemon uart)
add_dependencies(test_sim_uart gaitd-sim)
target_compile_definitions(test_sim_uart PRIVATE GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>")

# gaitd-sim on vcan (two feet, real time) into the SocketCAN driver and the decoders, with
# candump alongside: runs through tests/vcan/run-vcan-test.sh (tests/drivers/can.cmake).
add_executable(test_sim_vcan test_sim_vcan.cpp)
target_link_libraries(test_sim_vcan PRIVATE gaitd::drivers gaitd::proto gaitd::estimator
                                            GTest::gtest GTest::gtest_main gaitd::warnings)
target_compile_definitions(test_sim_vcan PRIVATE
  GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>" GAITD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_sim_vcan gaitd-sim)
gaitd_add_vcan_test(vcan.sim_native test_sim_vcan)
add_dependencies(vcan-tests test_sim_vcan)

# gaitd-sim through the shipped Xsens and J1939 DBC mappings into a candump log and back.
gaitd_add_test(test_sim_can_mappings
  SOURCES test_sim_can_mappings.cpp
  LIBS gaitd::drivers gaitd::proto gaitd::estimator
  LABELS daemon can)
add_dependencies(test_sim_can_mappings gaitd-sim)
target_compile_definitions(test_sim_can_mappings PRIVATE GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>")

# The daemon's parts, each in a fragment of its own.
include(${CMAKE_CURRENT_SOURCE_DIR}/offline_formats.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/study.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/config.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/store.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/server.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/gaitctl.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/units.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/gaitd.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/reliability.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/security.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/vcan_faults.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/calibrate.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/calibration_status.cmake OPTIONAL)
