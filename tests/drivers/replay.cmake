gaitd_add_test(test_drivers_replay
  SOURCES test_replay.cpp
  LIBS gaitd::drivers
  LABELS drivers)
