# gaitd's configuration file (included by daemon/CMakeLists.txt): daemon/src/config.*,
# documented in docs/configuration.md, example in systemd/gaitd.toml.
find_package(tomlplusplus 3 REQUIRED)  # Debian's libtomlplusplus-dev: the shared library

add_library(gaitd_config STATIC ${CMAKE_CURRENT_LIST_DIR}/src/config.cpp)
add_library(gaitd::config ALIAS gaitd_config)
target_include_directories(gaitd_config PUBLIC ${CMAKE_CURRENT_LIST_DIR}/src)
target_link_libraries(gaitd_config
  PUBLIC gaitd::drivers gaitd::proto gaitd::estimator
  PRIVATE tomlplusplus::tomlplusplus gaitd::warnings)
