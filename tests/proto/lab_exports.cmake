# The lab export readers and the format detection (proto/lab_exports.cmake); the tests that
# read ../shared/data fail when it is absent.
gaitd_add_test(test_lab_exports
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_lab_export_reader.cpp
  LIBS gaitd::proto
  LABELS proto)
