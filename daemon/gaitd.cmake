# gaitd, the daemon: its pipeline and client handling as a library (the tests use it), and
# the executable.
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_library(gaitd_core STATIC src/daemon.cpp src/notify.cpp src/recorder.cpp)
add_library(gaitd::core ALIAS gaitd_core)
target_include_directories(gaitd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(gaitd_core PUBLIC GAITD_RELEASE="${PROJECT_VERSION}")
target_link_libraries(gaitd_core
  PUBLIC gaitd::config gaitd::server gaitd::store gaitd::store_writer gaitd::drivers gaitd::proto gaitd::estimator
         spdlog::spdlog PkgConfig::SYSTEMD
  PRIVATE gaitd::warnings)

add_executable(gaitd src/gaitd_main.cpp)
target_link_libraries(gaitd PRIVATE gaitd::core CLI11::CLI11 gaitd::warnings)
install(TARGETS gaitd RUNTIME DESTINATION bin)
