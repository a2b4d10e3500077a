# The lab export formats gaitd-offline reads besides its own CSV (docs/offline-csv.md):
# Xsens MT Manager text exports, x-io CSV, gaitmap's two-header-row CSV and any CSV mapped by
# --columns (lab_export_reader.*, column_spec.*), and the detection of a recording's format
# from its first lines (recording_format.*). Here, not in drivers/, because they are file
# formats: proto/ holds every format's reader beside its spec (ARCHITECTURE.md).
target_sources(gaitd_proto PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/column_spec.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/recording_format.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/lab_export_headers.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/lab_export_reader.cpp)
