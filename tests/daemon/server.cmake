# The client server (daemon/src/client_server.hpp) on real Unix sockets in a temporary directory.
gaitd_add_test(test_client_server
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_client_server.cpp
  LIBS gaitd::server
  LABELS daemon)
