# Install rules for gaitd's systemd integration and its example configuration
# (docs/systemd.md). Included from the root CMakeLists.txt.
#
#   cmake --install build/release --prefix /usr
#
# gives /usr/bin/gaitd, /usr/lib/systemd/system/gaitd.{service,socket},
# /usr/lib/sysusers.d/gaitd.conf, /usr/lib/tmpfiles.d/gaitd.conf and /etc/gaitd/gaitd.toml:
# for the prefix /usr (and /), GNUInstallDirs puts the configuration in /etc, not /usr/etc;
# for /opt/NAME in /etc/opt/NAME; for any other prefix P (the default /usr/local) in P/etc.
#
# The prefix may be chosen when installing (`--prefix`), after configuring, so every path
# that depends on it is worked out at install time, not here: the service's ExecStart= and
# --config, and the units' Documentation=. (A unit rewritten at configure time would name
# /usr/local/bin/gaitd after `cmake --install --prefix /usr`.) DESTDIR is honoured.
#
# The configuration file is installed only where none exists yet: a reinstall must not undo
# a lab's edits. The shipped example is always installed as
# share/doc/gaitd/gaitd.toml.example.

option(GAITD_INSTALL_SYSTEMD "Install the systemd units, sysusers/tmpfiles snippets and the example configuration" ON)
if(NOT GAITD_INSTALL_SYSTEMD)
  return()
endif()

include(GNUInstallDirs)

# Not pkg-config's systemdsystemunitdir: on Debian it is /lib/systemd/system whatever the
# prefix. Relative paths are taken relative to the install prefix; systemd also reads
# /usr/local/lib/{systemd/system,sysusers.d,tmpfiles.d}.
set(GAITD_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING
    "Where the gaitd units go (relative: under the install prefix)")
set(GAITD_SYSUSERS_DIR "lib/sysusers.d" CACHE STRING
    "Where sysusers.d/gaitd.conf goes (relative: under the install prefix)")
set(GAITD_TMPFILES_DIR "lib/tmpfiles.d" CACHE STRING
    "Where tmpfiles.d/gaitd.conf goes (relative: under the install prefix)")

# All in the component "systemd" (`cmake --install BUILD --component systemd` installs these
# alone; a plain `cmake --install` installs every component).
install(FILES ${CMAKE_CURRENT_LIST_DIR}/gaitd.sysusers
        DESTINATION ${GAITD_SYSUSERS_DIR} RENAME gaitd.conf COMPONENT systemd)
install(FILES ${CMAKE_CURRENT_LIST_DIR}/gaitd.tmpfiles
        DESTINATION ${GAITD_TMPFILES_DIR} RENAME gaitd.conf COMPONENT systemd)
install(FILES ${PROJECT_SOURCE_DIR}/docs/systemd.md DESTINATION ${CMAKE_INSTALL_DOCDIR}
        COMPONENT systemd)

# What the install-time code below needs from configure time.
install(CODE "
set(_gaitd_src \"${CMAKE_CURRENT_LIST_DIR}\")
set(_gaitd_unit_dir \"${GAITD_SYSTEMD_UNIT_DIR}\")
set(_gaitd_bindir \"${CMAKE_INSTALL_BINDIR}\")
set(_gaitd_sysconfdir \"${CMAKE_INSTALL_SYSCONFDIR}\")
set(_gaitd_docdir \"${CMAKE_INSTALL_DOCDIR}\")
" COMPONENT systemd)

install(CODE [[
# A directory setting as GNUInstallDirs makes it absolute, but for the install-time prefix.
function(_gaitd_full out dir)
  if(IS_ABSOLUTE "${dir}")
    set(${out} "${dir}" PARENT_SCOPE)
  else()
    set(${out} "${CMAKE_INSTALL_PREFIX}/${dir}" PARENT_SCOPE)
  endif()
endfunction()
_gaitd_full(_gaitd_full_bindir "${_gaitd_bindir}")
_gaitd_full(_gaitd_full_docdir "${_gaitd_docdir}")
_gaitd_full(_gaitd_full_unit_dir "${_gaitd_unit_dir}")
# GNUInstallDirs' special cases for SYSCONFDIR: / and /usr -> /etc, /opt/NAME -> /etc/opt/NAME.
if(IS_ABSOLUTE "${_gaitd_sysconfdir}")
  set(_gaitd_full_sysconfdir "${_gaitd_sysconfdir}")
elseif(CMAKE_INSTALL_PREFIX MATCHES "^/(usr/?)?$")
  set(_gaitd_full_sysconfdir "/${_gaitd_sysconfdir}")
elseif(CMAKE_INSTALL_PREFIX MATCHES "^/opt/(.*)")
  string(REGEX REPLACE "/+$" "" _gaitd_opt "${CMAKE_MATCH_1}")
  set(_gaitd_full_sysconfdir "/${_gaitd_sysconfdir}/opt/${_gaitd_opt}")
else()
  set(_gaitd_full_sysconfdir "${CMAKE_INSTALL_PREFIX}/${_gaitd_sysconfdir}")
endif()
string(REGEX REPLACE "//+" "/" _gaitd_full_bindir "${_gaitd_full_bindir}")
string(REGEX REPLACE "//+" "/" _gaitd_full_docdir "${_gaitd_full_docdir}")
string(REGEX REPLACE "//+" "/" _gaitd_full_sysconfdir "${_gaitd_full_sysconfdir}")

# Writes TEXT to the absolute install path DEST (DESTDIR prepended), 0644, in the manifest.
function(_gaitd_install_text dest text)
  set(path "$ENV{DESTDIR}${dest}")
  message(STATUS "Installing: ${path}")
  get_filename_component(dir "${path}" DIRECTORY)
  file(MAKE_DIRECTORY "${dir}")
  file(WRITE "${path}" "${text}")
  file(CHMOD "${path}" PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
  list(APPEND CMAKE_INSTALL_MANIFEST_FILES "${path}")
  set(CMAKE_INSTALL_MANIFEST_FILES "${CMAKE_INSTALL_MANIFEST_FILES}" PARENT_SCOPE)
endfunction()

# The units, with the paths of this install.
foreach(_gaitd_unit gaitd.service gaitd.socket)
  file(READ "${_gaitd_src}/${_gaitd_unit}" _gaitd_text)
  string(REPLACE "\nExecStart=/usr/bin/gaitd --config /etc/gaitd/gaitd.toml\n"
    "\nExecStart=${_gaitd_full_bindir}/gaitd --config ${_gaitd_full_sysconfdir}/gaitd/gaitd.toml\n"
    _gaitd_text "${_gaitd_text}")
  string(REPLACE "\nDocumentation=file:/usr/share/doc/gaitd/"
                 "\nDocumentation=file:${_gaitd_full_docdir}/" _gaitd_text "${_gaitd_text}")
  _gaitd_install_text("${_gaitd_full_unit_dir}/${_gaitd_unit}" "${_gaitd_text}")
endforeach()

# The example configuration (written by the daemon's authors; may not exist yet).
set(_gaitd_example "${_gaitd_src}/gaitd.toml")
if(EXISTS "${_gaitd_example}")
  file(READ "${_gaitd_example}" _gaitd_text)
  _gaitd_install_text("${_gaitd_full_docdir}/gaitd.toml.example" "${_gaitd_text}")
  set(_gaitd_conf "${_gaitd_full_sysconfdir}/gaitd/gaitd.toml")
  if(EXISTS "$ENV{DESTDIR}${_gaitd_conf}")
    message(STATUS "Keeping: $ENV{DESTDIR}${_gaitd_conf} (the shipped example is "
                   "$ENV{DESTDIR}${_gaitd_full_docdir}/gaitd.toml.example)")
  else()
    _gaitd_install_text("${_gaitd_conf}" "${_gaitd_text}")
  endif()
else()
  message(STATUS "gaitd: ${_gaitd_example} does not exist; no configuration installed")
endif()
]] COMPONENT systemd)
