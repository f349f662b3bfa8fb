#!/usr/bin/env bash
# Installs everything sylva needs to build, test and run, from Debian 12 packages only.
# Idempotent and non-interactive; this is the only place the packages are listed.
#   toolchains/install-deps-debian.sh          build, run and test dependencies
#   toolchains/install-deps-debian.sh --cross  also the aarch64 cross compiler and qemu-user
set -euo pipefail

packages=(
  # toolchain
  g++ cmake ninja-build pkg-config make git
  # linear algebra, spatial search, ray casting
  libeigen3-dev libnanoflann-dev libembree-dev libtbb-dev
  # hardware: GPIO (libgpiod 1.6), SocketCAN headers, systemd notify
  libgpiod-dev linux-libc-dev libsystemd-dev
  # checksums (CRC-32 of recordings, the tree store, pose datagrams)
  libdeflate-dev
  # configuration and command line
  libtomlplusplus-dev libcli11-dev
  # exports (GeoPackage, GeoTIFF; ogrinfo/gdalinfo for the tests) and the crash-safe tree store
  libgdal-dev gdal-bin libsqlite3-dev
  # the live view: HTTP + server-sent events (cpp-httplib 0.11); headless Chromium and Python 3
  # for its end-to-end browser test (tests/cli/live_view.py)
  libcpp-httplib-dev chromium python3
  # tests, benchmarks, formatting, sanitizer runtimes
  libgtest-dev libgmock-dev googletest libbenchmark-dev clang-format clang-14 libclang-rt-14-dev
)
cross_packages=(g++-aarch64-linux-gnu qemu-user)

want=("${packages[@]}")
if [[ "${1:-}" == "--cross" ]]; then want+=("${cross_packages[@]}"); fi

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#want[@]} packages already installed"
  exit 0
fi

if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; else SUDO=; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
