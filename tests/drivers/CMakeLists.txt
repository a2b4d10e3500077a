# tests for drivers/
gaitd_add_test(test_drivers
  SOURCES test_csv_sample_reader.cpp
  LIBS gaitd::drivers
  LABELS drivers)
