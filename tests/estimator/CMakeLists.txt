gaitd_add_test(test_estimator
  SOURCES
    test_quaternion.cpp
    test_calibration.cpp
    test_phase_detector.cpp
    test_stride_estimator.cpp
    test_gait_events.cpp
    test_conditions.cpp
    test_stance_bias.cpp
    test_stance_tracker.cpp
    test_interval_integrator.cpp
    test_early_estimate.cpp
    test_gap_fill.cpp
    test_simulation.cpp
  LIBS gaitd::estimator
  LABELS estimator)
include(${CMAKE_CURRENT_SOURCE_DIR}/calibration_fit.cmake OPTIONAL)
