# systemd integration (systemd/, systemd/install.cmake, docs/systemd.md): the units as
# `cmake --install` writes them, checked with systemd-analyze (no running systemd needed).
# Skipped (77) where systemd-analyze is missing (Debian package systemd).
#
# Each test installs this build into a temporary DESTDIR, so it needs the installable
# targets built (`cmake --build`, as before any ctest run).
set(_gaitd_units_args ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${CMAKE_COMMAND})
if(TARGET gaitd)
  # ExecStart= then names the real daemon for `systemd-analyze verify`; else /bin/true.
  list(APPEND _gaitd_units_args $<TARGET_FILE:gaitd>)
endif()
foreach(_gaitd_units_mode install verify security)
  add_test(NAME systemd.${_gaitd_units_mode}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_units.sh ${_gaitd_units_mode}
                   ${_gaitd_units_args})
  set_tests_properties(systemd.${_gaitd_units_mode} PROPERTIES
    LABELS "daemon;systemd" SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()
