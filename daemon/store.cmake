# gaitd's persistence: strides and sessions in SQLite (docs/store.md).
find_package(SQLite3 REQUIRED)

add_library(gaitd_store STATIC src/store.cpp)
add_library(gaitd::store ALIAS gaitd_store)
target_include_directories(gaitd_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
# PRIVATE: store.hpp does not include <sqlite3.h> (static library: CMake still carries the
# link dependency to whatever links gaitd::store).
target_link_libraries(gaitd_store PRIVATE SQLite::SQLite3 gaitd::warnings)

# The store's writer thread (src/store_writer.hpp): commits off the daemon's io_context.
find_package(Boost 1.81 REQUIRED)
find_package(Threads REQUIRED)
add_library(gaitd_store_writer STATIC src/store_writer.cpp)
add_library(gaitd::store_writer ALIAS gaitd_store_writer)
target_link_libraries(gaitd_store_writer PUBLIC gaitd::store Boost::headers Threads::Threads
                                         PRIVATE gaitd::warnings)
