# The daemon's Unix-socket client server (src/client_server.hpp) on Boost.Asio, header-only.
# Boost 1.81, not Debian's default 1.74: see drivers/can.cmake and scripts/setup.sh.
find_package(Boost 1.81 REQUIRED)
find_package(spdlog REQUIRED)
add_library(gaitd_server STATIC ${CMAKE_CURRENT_LIST_DIR}/src/client_server.cpp)
add_library(gaitd::server ALIAS gaitd_server)
target_include_directories(gaitd_server PUBLIC ${CMAKE_CURRENT_LIST_DIR}/src)
target_link_libraries(gaitd_server PUBLIC Boost::headers spdlog::spdlog PRIVATE gaitd::warnings)
