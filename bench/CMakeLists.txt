# Benchmarks (Google Benchmark). Run from a Release build: build/release/bench/gaitd_bench
add_executable(gaitd_bench bench_estimator.cpp)
target_link_libraries(gaitd_bench PRIVATE gaitd::estimator benchmark::benchmark_main
                                          gaitd::warnings)
