# gaitd end to end (issue 9): each sensor's calibration in ?STATUS and DEVICE, the warning
# while its temperature is outside the table, a table refused for the declared ranges
# (included by tests/daemon/CMakeLists.txt).
gaitd_add_test(test_gaitd_calibration
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gaitd_calibration.cpp
  LIBS gaitd::proto gaitd::drivers gaitd::estimator nlohmann_json::nlohmann_json util
  LABELS daemon uart)
add_dependencies(test_gaitd_calibration gaitd gaitctl)
target_compile_definitions(test_gaitd_calibration PRIVATE
  GAITD_EXE="$<TARGET_FILE:gaitd>" GAITCTL_EXE="$<TARGET_FILE:gaitctl>")
