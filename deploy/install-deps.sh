#!/usr/bin/env bash
# Installs every Debian 12 package this project needs to build, test and run.
# Idempotent: packages already present are skipped; safe to run again.
# Usage: deploy/install-deps.sh        (as root, or with sudo available)
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config git ca-certificates
  # DDS: Fast DDS 2.9, its CDR library, the IDL generator (needs a JRE) and the CLI tools
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  # Eclipse Cyclone DDS 0.10 (C API + idlc): the other vendor of the interop test
  # (tests/interop; optional: the build skips that test without them)
  cyclonedds-dev cyclonedds-tools
  # algorithms
  libeigen3-dev liboctomap-dev libpcl-dev libopencv-dev libompl-dev libfcl-dev libccd-dev
  # persisted files and configuration
  libprotobuf-dev protobuf-compiler nlohmann-json3-dev
  # image I/O used by OpenCV for the raster exchange (float TIFF)
  libtiff-dev libpng-dev
  # record / replay chunk compression
  libzstd-dev liblz4-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # multi-host system tests (network namespaces, netem)
  iproute2 procps psmisc
  # DDS Security certificates and signed documents (deploy/security/make-security.sh)
  openssl
  # the demo script's summary and the benchmark scripts read JSON with it
  python3
  # fuzzing (tests/fuzz/run-fuzz.sh): clang, libFuzzer + sanitizer runtimes, llvm-symbolizer
  clang libclang-rt-14-dev llvm
  # the format check (tests/format/check-format.sh)
  clang-format
  # terrain-foxglove-bridge: the Foxglove WebSocket server (websocketpp 0.8, header-only, on
  # Boost.Asio; Boost.System is the one Boost library it links)
  libwebsocketpp-dev libboost-system-dev
  # its operator page's browser test (foxglove_operator_test): headless Chromium, driven by
  # puppeteer-core from npm (about 100 MB installed with its libraries)
  chromium
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# Node.js + npm for the MCAP ecosystem-compatibility test (@mcap/core reads our files). Debian's
# packages only when the machine has no node/npm yet (a NodeSource install also satisfies it).
if ! command -v npm >/dev/null 2>&1; then
  for p in nodejs npm; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "[install-deps] all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "[install-deps] installing ${#missing[@]} missing packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "[install-deps] done"
