# gaitd's configuration file (included by tests/daemon/CMakeLists.txt).
gaitd_add_test(test_config
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_config.cpp
  LIBS gaitd::config gaitd::proto gaitd::estimator
  LABELS daemon)
