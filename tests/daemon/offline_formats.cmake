# gaitd-offline on the lab exports (--format, --sensor, --columns) as a process; the tests on
# ../shared/data fail when it is absent.
gaitd_add_test(test_gaitd_offline_formats
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gaitd_offline_formats.cpp
  LIBS gaitd::estimator
  LABELS daemon)
add_dependencies(test_gaitd_offline_formats gaitd-offline)
target_compile_definitions(test_gaitd_offline_formats PRIVATE
  GAITD_OFFLINE_EXE="$<TARGET_FILE:gaitd-offline>")
