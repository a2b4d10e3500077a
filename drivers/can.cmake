# SocketCAN transport (drivers/include/gaitd/drivers/socketcan.hpp) on Boost.Asio, header-only.
# Boost 1.81, not Debian's default 1.74: see scripts/setup.sh. Linux only (linux/can.h).
# Tested against a real vcan interface by tests/vcan/ (docs/testing-vcan.md).
find_package(Boost 1.81 REQUIRED)
find_package(Threads REQUIRED)
target_sources(gaitd_drivers PRIVATE ${CMAKE_CURRENT_LIST_DIR}/src/socketcan.cpp)
target_link_libraries(gaitd_drivers PUBLIC Boost::headers Threads::Threads)
target_sources(gaitd_drivers PRIVATE ${CMAKE_CURRENT_LIST_DIR}/src/can_source.cpp)
