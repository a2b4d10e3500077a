# gaitd-calibrate as a process: simulated sessions in, calibration files out, then the
# estimator (gaitd-offline) with the recovered table against the true one.
gaitd_add_test(test_gaitd_calibrate
  SOURCES test_gaitd_calibrate.cpp
  LIBS gaitd::proto gaitd::estimator nlohmann_json::nlohmann_json
  LABELS daemon)
add_dependencies(test_gaitd_calibrate gaitd-calibrate gaitd-offline)
target_compile_definitions(test_gaitd_calibrate PRIVATE
  GAITD_CALIBRATE_EXE="$<TARGET_FILE:gaitd-calibrate>"
  GAITD_OFFLINE_EXE="$<TARGET_FILE:gaitd-offline>")
