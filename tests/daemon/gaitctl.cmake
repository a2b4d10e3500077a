# gaitctl: its formatting and line handling in process, its socket reader and the executable
# against a scripted server on a Unix socket (not gaitd: that end-to-end test is elsewhere).
gaitd_add_test(test_gaitctl_format
  SOURCES test_gaitctl_format.cpp
  LIBS gaitd::gaitctl_core gaitd::proto
  LABELS daemon)
add_dependencies(test_gaitctl_format gaitctl)
target_compile_definitions(test_gaitctl_format PRIVATE GAITCTL_EXE="$<TARGET_FILE:gaitctl>")
