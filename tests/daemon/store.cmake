# gaitd's SQLite store, on real database files in a temporary directory (SQLite itself too:
# the tests inspect and prepare files with a second connection).
find_package(SQLite3 REQUIRED)
gaitd_add_test(test_store
  SOURCES test_store.cpp
  LIBS gaitd::store gaitd::store_writer SQLite::SQLite3
  LABELS daemon store)
