# Wire and file formats, each a versioned, documented spec plus its codec.
#   calibration-file.md   the calibration file (JSON), read and written by calibration_file.*
find_package(nlohmann_json 3.11 REQUIRED)

add_library(gaitd_proto
  src/errors.cpp
  src/calibration_file.cpp
  src/line_reader.cpp)
add_library(gaitd::proto ALIAS gaitd_proto)
target_include_directories(gaitd_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gaitd_proto
  PUBLIC gaitd::estimator
  PRIVATE nlohmann_json::nlohmann_json gaitd::warnings)

# Each family of formats / transports adds its sources and tests in a fragment of its own.
include(${CMAKE_CURRENT_SOURCE_DIR}/uart.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/can.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/candump.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/client.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/lab_exports.cmake OPTIONAL)
