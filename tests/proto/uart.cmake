# tests for the UART wire formats in proto/ (included by tests/proto/CMakeLists.txt)
gaitd_add_test(test_proto_uart
  SOURCES
    ${CMAKE_CURRENT_LIST_DIR}/test_native_uart.cpp
    ${CMAKE_CURRENT_LIST_DIR}/test_xbus.cpp
  LIBS gaitd::proto
  LABELS proto)
