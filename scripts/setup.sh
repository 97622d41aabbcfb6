#!/usr/bin/env bash
# Installs the system packages embrace needs to build and test, when they are missing:
# Embree (headers + library), libclang for bindgen, pkg-config, and a TTF font for chart labels;
# then Intel Open Image Denoise for the cargo feature `denoise` (scripts/oidn.sh, which never fails).
set -euo pipefail
packages=(libembree-dev libclang-dev pkg-config fonts-dejavu-core)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install a current Rust toolchain (https://rustup.rs) and re-run" >&2
  exit 1
fi
"$(dirname "$0")/oidn.sh"
