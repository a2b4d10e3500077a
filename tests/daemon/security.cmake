# Issue 7, security and load (docs/security.md).
find_package(nlohmann_json 3.11 REQUIRED)

# Who reaches gaitd's socket (a second identity: forked children that drop to nobody), what a
# request can do, what the units promise. The identity tests need root and skip otherwise.
gaitd_add_test(test_security
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_security.cpp
  LIBS gaitd::drivers gaitd::estimator nlohmann_json::nlohmann_json
  LABELS daemon security)
add_dependencies(test_security gaitd)
target_compile_definitions(test_security PRIVATE GAITD_EXE="$<TARGET_FILE:gaitd>")

# 200 clients on gaitd with four simulated feet, 20 of them stalled: 8 s here;
# GAITD_LOAD_SECONDS=300 for the long run by hand (the timeout then does not apply: run the
# test binary itself, or ctest --timeout).
gaitd_add_test(test_load
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_load.cpp
  LIBS gaitd::store gaitd::drivers gaitd::estimator nlohmann_json::nlohmann_json
  LABELS daemon load)
add_dependencies(test_load gaitd)
target_compile_definitions(test_load PRIVATE GAITD_EXE="$<TARGET_FILE:gaitd>")
