# UART transport (boost::asio::serial_port). Boost 1.81: see scripts/setup.sh.
find_package(Boost 1.81 REQUIRED)
find_package(Threads REQUIRED)
target_sources(gaitd_drivers PRIVATE src/serial_port.cpp)
target_link_libraries(gaitd_drivers PUBLIC Boost::headers Threads::Threads)
