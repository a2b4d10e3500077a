# gaitd's CAN path under faults (interface deleted and re-created, error frames and bus-off,
# the sensor silent and power-cycled, a flood at the bus's saturation rate) and under load (1
# to 64 sensors on up to four buses): gaitd, gaitd-sim
# or the test's own sender, and a client, on vcan inside User-Mode Linux through
# tests/vcan/run-vcan-test.sh (gaitd_add_vcan_test: tests/drivers/can.cmake).
add_executable(test_gaitd_vcan_faults test_gaitd_vcan_faults.cpp)
target_link_libraries(test_gaitd_vcan_faults PRIVATE
  gaitd::drivers nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main gaitd::warnings)
target_compile_definitions(test_gaitd_vcan_faults PRIVATE
  GAITD_EXE="$<TARGET_FILE:gaitd>" GAITD_SIM_EXE="$<TARGET_FILE:gaitd-sim>")
add_dependencies(test_gaitd_vcan_faults gaitd gaitd-sim)
gaitd_add_vcan_test(vcan.gaitd_faults test_gaitd_vcan_faults --gtest_filter=GaitdVcanFaults.*)
# The scaling run of issue 8 (docs/performance.md): 1 to 64 sensors, the last on four buses.
gaitd_add_vcan_test(vcan.gaitd_load test_gaitd_vcan_faults --gtest_filter=GaitdVcanLoad.*)
add_dependencies(vcan-tests test_gaitd_vcan_faults)
