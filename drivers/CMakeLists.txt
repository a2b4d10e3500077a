# Transports and replay. So far: the offline CSV reader (docs/offline-csv.md).
add_library(gaitd_drivers
  src/csv_sample_reader.cpp
  src/link_state.cpp)
add_library(gaitd::drivers ALIAS gaitd_drivers)
target_include_directories(gaitd_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gaitd_drivers PUBLIC gaitd::proto gaitd::estimator PRIVATE gaitd::warnings)

# Each family of formats / transports adds its sources and tests in a fragment of its own.
include(${CMAKE_CURRENT_SOURCE_DIR}/can.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/uart.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/replay.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/sim.cmake OPTIONAL)
