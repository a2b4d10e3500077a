# The estimator: a pure library. Eigen only: no I/O, no clock, no logging, no Boost.
add_library(gaitd_estimator
  src/calibration.cpp
  src/calibration_fit.cpp
  src/calibration_sim.cpp
  src/early_estimate.cpp
  src/estimator_settings.cpp
  src/gait_events.cpp
  src/gap_fill.cpp
  src/interval_integrator.cpp
  src/phase_detector.cpp
  src/stance_bias.cpp
  src/stance_tracker.cpp
  src/stride_estimator.cpp
  src/simulation.cpp
  src/types.cpp)
add_library(gaitd::estimator ALIAS gaitd_estimator)
target_include_directories(gaitd_estimator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gaitd_estimator PUBLIC Eigen3::Eigen PRIVATE gaitd::warnings)
target_compile_options(gaitd_estimator PRIVATE -fno-math-errno)
