# gaitd under faults (issue 7): kill -9 and the store, the watchdog stall hook, abusive
# clients, serial faults. GAITD_RELIABILITY_KILLS=N runs the kill test N times (default 5).
find_package(SQLite3 REQUIRED)
gaitd_add_test(test_reliability
  SOURCES test_reliability.cpp
  LIBS gaitd::drivers gaitd::proto gaitd::estimator nlohmann_json::nlohmann_json SQLite::SQLite3
       util
  LABELS daemon reliability)
add_dependencies(test_reliability gaitd)
target_compile_definitions(test_reliability PRIVATE GAITD_EXE="$<TARGET_FILE:gaitd>")

# The notify protocol sender: never blocks on a manager that does not read.
gaitd_add_test(test_notify
  SOURCES test_notify.cpp
  LIBS gaitd::core
  LABELS daemon reliability)
