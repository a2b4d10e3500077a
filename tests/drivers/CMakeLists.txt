# tests for drivers/
gaitd_add_test(test_drivers
  SOURCES test_csv_sample_reader.cpp
  LIBS gaitd::drivers
  LABELS drivers)

# Each family of formats / transports adds its sources and tests in a fragment of its own.
include(${CMAKE_CURRENT_SOURCE_DIR}/can.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/uart.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/replay.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/sim.cmake OPTIONAL)
