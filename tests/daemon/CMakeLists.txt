# tests for daemon/
find_package(nlohmann_json 3.11 REQUIRED)

# The pieces of gaitd-offline, in process.
gaitd_add_test(test_offline_core
  SOURCES test_offline_core.cpp
  LIBS gaitd::offline_core nlohmann_json::nlohmann_json
  LABELS daemon)

# gaitd-offline as a process.
gaitd_add_test(test_gaitd_offline
  SOURCES test_gaitd_offline.cpp
  LIBS gaitd::estimator nlohmann_json::nlohmann_json
  LABELS daemon)
add_dependencies(test_gaitd_offline gaitd-offline)
target_compile_definitions(test_gaitd_offline PRIVATE
  GAITD_OFFLINE_EXE="$<TARGET_FILE:gaitd-offline>")
