#!/usr/bin/env bash
# Installs the Debian 12 packages biscale needs to build and test. Idempotent:
# packages already present are not touched, and apt is not contacted at all when
# nothing is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ccache
  libeigen3-dev libblis-serial-dev libceres-dev libflann-dev liblz4-dev zlib1g-dev
  libopencv-dev libopenexr-dev libtiff-dev libpng-dev
  libaravis-dev libusb-1.0-0-dev aravis-tools libv4l-dev iproute2 util-linux python3
  libgtest-dev libgmock-dev clang libclang-rt-14-dev
  libcli11-dev nlohmann-json3-dev libtbb-dev libssl-dev lib3mf-dev
  chromium fonts-dejavu-core admesh
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run as root (or with sudo) to install them" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
