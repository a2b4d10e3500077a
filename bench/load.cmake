# gaitd-load (included by bench/CMakeLists.txt): gaitd under load on the host path — simulated
# units on pseudo-terminals (native UART v1), watching clients, frames lost, CPU, memory and
# the STRIDE latency. `gaitd-load --help`; the figures are for docs/performance.md.
if(TARGET gaitd AND TARGET gaitd_config)
  find_package(CLI11 2.1 REQUIRED)
  find_package(nlohmann_json 3.11 REQUIRED)
  find_package(Threads REQUIRED)
  add_executable(gaitd-load
    ${CMAKE_CURRENT_LIST_DIR}/gaitd_load.cpp
    ${CMAKE_CURRENT_LIST_DIR}/gaitd_load_io.cpp
    ${CMAKE_CURRENT_LIST_DIR}/gaitd_load_sim.cpp)
  target_link_libraries(gaitd-load PRIVATE
    gaitd::config gaitd::drivers gaitd::proto gaitd::estimator
    CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads util gaitd::warnings)
  # The gaitd built alongside, by default.
  target_compile_definitions(gaitd-load PRIVATE GAITD_EXE="$<TARGET_FILE:gaitd>")
  add_dependencies(gaitd-load gaitd)

  if(BUILD_TESTING)
    # A short smoke run: nothing lost, every stride to every client, counts agree, gaitd exits
    # 0; the I/O floor's reader beside gaitd takes every byte of the same frames. Performance
    # is reported, never asserted. The full runs are by hand (docs/performance.md).
    add_test(NAME load.host_smoke
      COMMAND gaitd-load --sensors 4 --clients 5 --seconds 4 --warmup 1 --check --io-floor)
    set_tests_properties(load.host_smoke PROPERTIES LABELS load TIMEOUT 60)
  endif()
endif()
