find_package(GTest REQUIRED)
include(GoogleTest)

# gaitd_add_test(NAME SOURCES... LIBS libs... [LABELS labels...])
function(gaitd_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main
                                        gaitd::warnings)
  target_compile_definitions(${name} PRIVATE
    GAITD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GAITD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS)
  # The labels go on the discovered tests from a ctest file of our own, read after the one
  # gtest_discover_tests writes (it sets ${name}_TESTS): its PROPERTIES would keep only the
  # first of several labels, so that ctest -L reliability found nothing.
  if(T_LABELS)
    set(labels_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
    file(WRITE "${labels_file}"
         "if(DEFINED ${name}_TESTS)\n"
         "  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${T_LABELS}\")\n"
         "endif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_file}")
  endif()
endfunction()

add_subdirectory(estimator)
add_subdirectory(proto)
add_subdirectory(drivers)
add_subdirectory(daemon)
include(${CMAKE_CURRENT_SOURCE_DIR}/accuracy/accuracy.cmake)
