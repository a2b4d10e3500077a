# gaitd-offline: the estimator on recorded CSV files and on the paper's simulated walk.
# (The daemon proper, gaitd, and gaitctl will live here too.)
find_package(CLI11 2.1 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)

# The pieces of gaitd-offline, as a library so that tests can use them.
add_library(gaitd_offline_core STATIC
  src/csv_output.cpp
  src/file_streams.cpp
  src/number_format.cpp
  src/offline_options.cpp
  src/offline_pipeline.cpp
  src/rate_estimate.cpp
  src/run_candump.cpp
  src/run_recording.cpp
  src/run_simulation.cpp
  src/settings_check.cpp
  src/stride_json.cpp)
add_library(gaitd::offline_core ALIAS gaitd_offline_core)
target_include_directories(gaitd_offline_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(gaitd_offline_core
  PUBLIC gaitd::drivers gaitd::proto gaitd::estimator
  PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json gaitd::warnings)

add_executable(gaitd-offline src/gaitd_offline_main.cpp)
target_link_libraries(gaitd-offline PRIVATE gaitd::offline_core gaitd::warnings)
install(TARGETS gaitd-offline RUNTIME DESTINATION bin)

# gaitd-sim: the simulated walk on CAN, a serial line / pseudo-terminal, or a candump log.
add_executable(gaitd-sim src/gaitd_sim_main.cpp src/sim_emitter.cpp)
target_link_libraries(gaitd-sim PRIVATE gaitd::offline_core gaitd::drivers CLI11::CLI11 util
                                        gaitd::warnings)
target_compile_definitions(gaitd-sim PRIVATE
  GAITD_CAN_MAPPING_DIR="${PROJECT_SOURCE_DIR}/proto/can")
install(TARGETS gaitd-sim RUNTIME DESTINATION bin)

# The daemon's parts, each in a fragment of its own.
include(${CMAKE_CURRENT_SOURCE_DIR}/study.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/config.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/store.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/server.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/gaitctl.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/gaitd.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/calibrate.cmake OPTIONAL)

# Test builds only (BUILD_TESTING on; the release preset has it off): gaitd's fault hooks for
# tests/daemon/test_reliability.cpp, armed only through GAITD_TEST_STALL_MS (daemon.cpp).
if(BUILD_TESTING AND TARGET gaitd_core)
  target_compile_definitions(gaitd_core PRIVATE GAITD_TEST_FAULT_HOOKS=1)
endif()
