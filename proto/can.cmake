# CAN formats (included by proto/CMakeLists.txt):
#   can/native-can-v1.md, can/gaitd-native-v1.dbc   gaitd's own CAN protocol (native_can.*)
#   can/mappings.md                                  the DBC subset and the mapping files
#                                                     of the DBC-driven decoder (dbc.*,
#                                                     can_signal_decoder.*)
#   can/*.dbc, can/*.toml                            shipped DBC and mapping files
find_package(tomlplusplus 3 REQUIRED)

target_sources(gaitd_proto PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/dbc.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/native_can.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/can_signal_decoder.cpp)
target_link_libraries(gaitd_proto PRIVATE tomlplusplus::tomlplusplus)
