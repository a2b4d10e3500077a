cmake_minimum_required(VERSION 3.25)
project(gaitd VERSION 0.3.0 LANGUAGES CXX
        DESCRIPTION "Stride length and foot orientation daemon for gait laboratories")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(GAITD_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(GAITD_SANITIZE "Build with sanitizers (GAITD_SANITIZERS, default ASan and UBSan)" OFF)
set(GAITD_SANITIZERS "address,undefined" CACHE STRING
    "With GAITD_SANITIZE: the -fsanitize= list (\"undefined\" for code that must run inside
    User-Mode Linux, where ASan cannot map its shadow memory: the ci-vcan preset)")
option(GAITD_BUILD_BENCH "Build the Google Benchmark benchmarks in bench/" ON)
option(GAITD_FUZZ "Build the libFuzzer targets in tests/fuzz/ (clang; the fuzz preset)" OFF)
set(GAITD_MARCH "" CACHE STRING
    "Build for a CPU family: -march=GAITD_MARCH (native, x86-64-v3, ...). Empty: the compiler's
    portable default. Faster where it allows AVX2 and FMA (docs/performance.md), and the binary
    then runs only on such CPUs")
include(CTest)  # BUILD_TESTING, ON by default

if(GAITD_MARCH)
  include(CheckCXXCompilerFlag)
  string(MAKE_C_IDENTIFIER "GAITD_MARCH_OK_${GAITD_MARCH}" march_ok)
  check_cxx_compiler_flag("-march=${GAITD_MARCH}" ${march_ok})
  if(NOT ${march_ok})
    message(FATAL_ERROR "GAITD_MARCH=${GAITD_MARCH}: the compiler does not accept -march=${GAITD_MARCH}")
  endif()
  add_compile_options(-march=${GAITD_MARCH})
  message(STATUS "gaitd: built for -march=${GAITD_MARCH}")
endif()

# Warnings for the project's own targets (dependencies are included as system headers).
# Not -Wnull-dereference: after inlining it fires inside Boost.Asio's own headers.
add_library(gaitd_warnings INTERFACE)
target_compile_options(gaitd_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wformat=2 -Wimplicit-fallthrough
  -Wmisleading-indentation -Wduplicated-cond -Wlogical-op
  $<$<BOOL:${GAITD_WERROR}>:-Werror>)
add_library(gaitd::warnings ALIAS gaitd_warnings)

set(GAITD_ASAN OFF)
if(GAITD_SANITIZE)
  add_compile_options(-fsanitize=${GAITD_SANITIZERS} -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${GAITD_SANITIZERS})
  if(GAITD_SANITIZERS MATCHES "address")
    set(GAITD_ASAN ON)
  else()
    add_compile_definitions(_GLIBCXX_ASSERTIONS)
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Dependencies point one way: daemon -> drivers -> proto -> estimator.
add_subdirectory(estimator)
add_subdirectory(proto)
add_subdirectory(drivers)
add_subdirectory(daemon)
include(${PROJECT_SOURCE_DIR}/systemd/install.cmake OPTIONAL)

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(GAITD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(GAITD_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
