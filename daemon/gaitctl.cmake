# gaitctl: the command-line client (plain POSIX socket + poll, no Asio). Its formatting and
# the socket reader are a library so that tests/daemon/test_gaitctl_format.cpp can use them.
find_package(CLI11 2.1 REQUIRED)
add_library(gaitctl_core STATIC src/gaitctl_format.cpp src/gaitctl_socket.cpp)
add_library(gaitd::gaitctl_core ALIAS gaitctl_core)
target_include_directories(gaitctl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(gaitctl_core PUBLIC gaitd::proto PRIVATE gaitd::warnings)

add_executable(gaitctl src/gaitctl_main.cpp)
target_link_libraries(gaitctl PRIVATE gaitd::gaitctl_core gaitd::proto CLI11::CLI11
                                      gaitd::warnings)
target_compile_definitions(gaitctl PRIVATE GAITCTL_RELEASE="${PROJECT_VERSION}")
install(TARGETS gaitctl RUNTIME DESTINATION bin)
