# Benchmarks (Google Benchmark): per-sample cost of the estimator against the floor of any
# orientation filter, the wire decoders, the STRIDE line, and gaitd-offline's parse and
# processing rates. Run from a Release build:
#   build/release/bench/gaitd_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
add_executable(gaitd_bench bench_estimator.cpp bench_proto.cpp bench_offline.cpp)
target_link_libraries(gaitd_bench PRIVATE gaitd::offline_core gaitd::drivers gaitd::proto
                                          gaitd::estimator benchmark::benchmark_main
                                          gaitd::warnings)
# The shipped CAN mappings (proto/can/*.toml) are read from the source tree.
target_compile_definitions(gaitd_bench PRIVATE GAITD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The daemon load tool (gaitd-load: sensors on pseudo-terminals, clients, latency).
include(${CMAKE_CURRENT_SOURCE_DIR}/load.cmake OPTIONAL)
