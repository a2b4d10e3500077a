# gaitctl: its formatting and line handling in process, and its socket reader against a
# peer on a Unix socket (the executable against a running gaitd: tests/daemon/test_gaitd.cpp).
gaitd_add_test(test_gaitctl_format
  SOURCES test_gaitctl_format.cpp
  LIBS gaitd::gaitctl_core gaitd::proto
  LABELS daemon)
