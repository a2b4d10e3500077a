# tests for the CAN formats of proto/ (included by tests/proto/CMakeLists.txt):
# the DBC subset, the native CAN protocol and the DBC-driven signal decoder.
gaitd_add_test(test_proto_can
  SOURCES test_dbc.cpp test_native_can.cpp test_can_signal_decoder.cpp
  LIBS gaitd::proto
  LABELS proto)
