# Replay of CSV recordings and candump logs through the io_context.
find_package(Boost 1.81 REQUIRED)
target_sources(gaitd_drivers PRIVATE src/replay.cpp)
target_link_libraries(gaitd_drivers PUBLIC Boost::headers)
