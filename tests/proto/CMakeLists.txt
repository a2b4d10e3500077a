# tests for proto/
gaitd_add_test(test_proto
  SOURCES test_calibration_file.cpp test_line_reader.cpp
  LIBS gaitd::proto
  LABELS proto)

# Each family of formats / transports adds its sources and tests in a fragment of its own.
include(${CMAKE_CURRENT_SOURCE_DIR}/uart.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/can.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/candump.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/client.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/lab_exports.cmake OPTIONAL)
