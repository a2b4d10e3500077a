# The simulated unit (the paper's walk as a real unit sends it), for gaitd-sim and tests.
target_sources(gaitd_drivers PRIVATE src/sim_unit.cpp)
target_sources(gaitd_drivers PRIVATE src/sample_source.cpp)
target_sources(gaitd_drivers PRIVATE src/sim_source.cpp)
