# tests for proto/
gaitd_add_test(test_proto
  SOURCES test_calibration_file.cpp
  LIBS gaitd::proto
  LABELS proto)
