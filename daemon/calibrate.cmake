# gaitd-calibrate: a temperature-indexed calibration file from recordings (docs/calibration.md).
add_executable(gaitd-calibrate src/gaitd_calibrate_main.cpp)
target_link_libraries(gaitd-calibrate PRIVATE gaitd::offline_core gaitd::drivers gaitd::proto
                                              gaitd::estimator CLI11::CLI11 gaitd::warnings)
install(TARGETS gaitd-calibrate RUNTIME DESTINATION bin)
