# The calibration fit (gaitd-calibrate's library) and the simulated calibration session.
gaitd_add_test(test_calibration_fit
  SOURCES test_calibration_fit.cpp
  LIBS gaitd::estimator
  LABELS estimator)
