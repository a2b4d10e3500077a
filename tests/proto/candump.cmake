gaitd_add_test(test_proto_candump
  SOURCES test_candump_log.cpp
  LIBS gaitd::proto
  LABELS proto)
