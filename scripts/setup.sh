#!/bin/sh
# Installs everything gaitd needs to build, test and run, from Debian 12's packages only.
# This is the one list of the project's dependencies; CI runs this same script.
#
# Boost: Debian's default libboost-dev (1.74) fails to compile boost/asio.hpp under g++ 12
# in C++20 mode (asio/awaitable.hpp uses std::exchange without <utility>), so gaitd uses
# libboost1.81-dev, which Debian 12 also ships; the two conflict, so libboost-dev is not
# installed.
#
# user-mode-linux, kmod, can-utils and iproute2 run the SocketCAN tests on a virtual CAN bus
# inside a User-Mode Linux guest when the host kernel has no CAN (tests/vcan/).
#
# systemd provides systemd-analyze, which checks the unit files (tests/daemon/units.cmake);
# sqlite3 and socat are the tools the docs use to look into the store and talk to the socket.
set -eu

PACKAGES="
  build-essential g++ cmake ninja-build pkg-config git
  libeigen3-dev
  libboost1.81-dev
  libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libtomlplusplus-dev
  libsqlite3-dev sqlite3 libsystemd-dev systemd socat
  user-mode-linux kmod can-utils iproute2
  python3 python3-numpy python3-matplotlib
  clang libclang-rt-14-dev
"

if [ "$(id -u)" -eq 0 ]; then
  SUDO=""
elif command -v sudo >/dev/null 2>&1; then
  SUDO="sudo"
else
  echo "setup.sh: run as root or install sudo: apt-get needs root to install packages" >&2
  exit 1
fi

# Skip the network when everything is already installed.
missing=""
for p in $PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -z "$missing" ]; then
  echo "setup.sh: all packages present"
  exit 0
fi

echo "setup.sh: installing:$missing"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
# shellcheck disable=SC2086
$SUDO apt-get install -y -q --no-install-recommends $missing
echo "setup.sh: done"
