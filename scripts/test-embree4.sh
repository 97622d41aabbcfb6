#!/usr/bin/env bash
# Builds and tests embrace against Embree 4 (Debian trixie's libembree-dev) in a debootstrap
# chroot, with this machine's Rust toolchain and this checkout bind-mounted into it.
#
# What it checks: the build takes cfg(embree4) and links libembree4.so.4; the test suite passes
# there (`cargo test --features obvhs`, the backend cross-checks and CLI tests included, or the
# cargo test arguments in EMBREE4_TESTS); `--stats` reports embree_version 4.x; a bundled scene
# renders byte-identical to the render of the same arguments by this machine's own build (Embree 3
# on Debian bookworm).
#
# Needs root (debootstrap, chroot, mount) and a Debian mirror the first time. Cached between runs:
# the chroot in $EMBREE4_CACHE (default ~/.cache/embrace-embree4) and its cargo target folder in
# target/embree4, seeded from this checkout's target/debug (the dependencies are the same crates
# built the same way; only embrace itself, whose bindings come from the Embree headers, is rebuilt).
# Environment: EMBREE4_CACHE, DEBIAN_MIRROR (default http://deb.debian.org/debian), EMBREE4_SUITE
# (default trixie), EMBREE4_TESTS (default "--features obvhs").
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd -P)"
CACHE="${EMBREE4_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/embrace-embree4}"
SUITE="${EMBREE4_SUITE:-trixie}"
MIRROR="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
TESTS="${EMBREE4_TESTS:---features obvhs}"
CHROOT="$CACHE/$SUITE"
TARGET="$ROOT/target/embree4"
PACKAGES=(libembree-dev libclang-dev pkg-config fonts-dejavu-core gcc libc6-dev ca-certificates)
# One 64×64 tile, so that the EXR's bytes do not depend on the order its tiles were compressed in.
SCENE_ARGS=(scenes/studio.glb --width 64 --height 64 --spp 16 --seed 7 --quiet)

say() { echo "test-embree4: $*" >&2; }
die() { say "$*"; exit 1; }

[ "$(id -u)" -eq 0 ] || die "needs root (debootstrap, chroot and bind mounts); run it with sudo"
command -v cargo >/dev/null || die "cargo not found"

# Retries a command that reaches the network: a mirror's hiccup must not fail the run.
retry() {
  local n
  for n in 1 2 3 4; do
    "$@" && return 0
    [ "$n" -lt 4 ] || break
    say "attempt $n of '$*' failed; retrying in $((n * 20)) s"
    sleep $((n * 20))
  done
  return 1
}

# Mounts left under a chroot by a run that was killed: undone first, and never deleted through.
unmount_under() {
  local m
  for m in $(awk -v p="$1" 'index($2, p) == 1 { print $2 }' /proc/mounts | sort -r); do
    umount -l "$m" || die "cannot unmount $m"
  done
}

MOUNTS=()
cleanup() {
  local i
  for ((i = ${#MOUNTS[@]} - 1; i >= 0; i--)); do
    umount -l "${MOUNTS[$i]}" 2>/dev/null || say "could not unmount ${MOUNTS[$i]}"
  done
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

bind() { # bind SOURCE TARGET-INSIDE-CHROOT
  mkdir -p "$CHROOT$2"
  mount --bind "$1" "$CHROOT$2"
  MOUNTS+=("$CHROOT$2")
}

start=$(date +%s)
unmount_under "$CHROOT"

# 1. The chroot, made once: debootstrap into a scratch folder, moved into place only when complete,
#    so that an interrupted run never leaves a half-made chroot that looks ready.
if ! command -v debootstrap >/dev/null; then
  retry apt-get update -qq
  retry env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap
fi
if [ ! -e "$CHROOT/.embrace-ready" ]; then
  say "creating the $SUITE chroot in $CHROOT (a few minutes, once)"
  mkdir -p "$CACHE"
  unmount_under "$CHROOT.partial"
  rm -rf --one-file-system "$CHROOT.partial" "$CHROOT"
  include=$(IFS=,; echo "${PACKAGES[*]}")
  make_chroot() {
    rm -rf --one-file-system "$CHROOT.partial"
    debootstrap --variant=minbase --include="$include" "$SUITE" "$CHROOT.partial" "$MIRROR"
  }
  retry make_chroot || die "debootstrap failed (mirror $MIRROR)"
  mv "$CHROOT.partial" "$CHROOT"
  touch "$CHROOT/.embrace-ready"
fi
# A cached chroot made with fewer packages gets the missing ones.
if chroot "$CHROOT" dpkg-query -W -f='${Status}\n' "${PACKAGES[@]}" 2>/dev/null | grep -qv "install ok installed"; then
  cp /etc/resolv.conf "$CHROOT/etc/resolv.conf"
  retry chroot "$CHROOT" apt-get update -qq
  retry chroot "$CHROOT" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${PACKAGES[@]}"
fi
embree=$(chroot "$CHROOT" dpkg-query -W -f='${Version}' libembree-dev)
say "chroot ready after $(($(date +%s) - start)) s: libembree-dev $embree"

# 2. This machine's build of the same test profile: the seed of the chroot's target folder, and the
#    Embree 3 binary the render is compared with.
cargo test --manifest-path "$ROOT/Cargo.toml" $TESTS --no-run --quiet
if [ ! -d "$TARGET/debug" ]; then
  mkdir -p "$TARGET/debug"
  cp -a "$ROOT/target/debug/deps" "$ROOT/target/debug/build" "$ROOT/target/debug/.fingerprint" "$TARGET/debug/"
  # Not embrace itself: its bindings come from the headers, whose change cargo would not notice.
  cargo clean --manifest-path "$ROOT/Cargo.toml" --target-dir "$TARGET" -p embrace --quiet
fi

# 3. Mounts: the kernel's file systems, the toolchain, the checkout at its own path (so that
#    cargo's fingerprints match), and the shared assets when present.
CARGO_DIR="${CARGO_HOME:-$HOME/.cargo}"
RUSTUP_DIR="$(rustup show home 2>/dev/null || echo "${RUSTUP_HOME:-$HOME/.rustup}")"
TOOLCHAIN="$(rustup show active-toolchain 2>/dev/null | cut -d' ' -f1 || true)"
mkdir -p "$CHROOT/proc"
mount -t proc proc "$CHROOT/proc"
MOUNTS+=("$CHROOT/proc")
bind /dev /dev
bind "$CARGO_DIR" "$CARGO_DIR"
[ -d "$RUSTUP_DIR" ] && bind "$RUSTUP_DIR" "$RUSTUP_DIR"
bind "$ROOT" "$ROOT"
if [ -d "$ROOT/../shared/assets" ]; then
  bind "$(cd "$ROOT/../shared" && pwd -P)" "$(dirname "$ROOT")/shared"
fi

in_chroot() {
  chroot "$CHROOT" env -i HOME="$HOME" PATH="$CARGO_DIR/bin:/usr/local/bin:/usr/bin:/bin" \
    CARGO_HOME="$CARGO_DIR" RUSTUP_HOME="$RUSTUP_DIR" ${TOOLCHAIN:+RUSTUP_TOOLCHAIN=$TOOLCHAIN} \
    CARGO_TARGET_DIR="$TARGET" CARGO_TERM_COLOR=never LANG=C.UTF-8 \
    bash -c "cd '$ROOT' && $1"
}

# 4. Build and test inside, offline: the registry is this machine's, already fetched.
say "building and testing: cargo test $TESTS"
in_chroot "cargo test --offline $TESTS"
bin="$TARGET/debug/embrace"
links=$(in_chroot "ldd '$bin'")
grep -q 'libembree4\.so\.4' <<<"$links" || die "$bin does not link libembree4.so.4: $links"

# 5. The version it reports, and a render that must match this machine's.
out="$TARGET/check"
mkdir -p "$out"
in_chroot "'$bin' render ${SCENE_ARGS[*]} -o '$out/embree4.exr' --stats '$out/embree4.json'"
version=$(grep -o '"embree_version": *"[^"]*"' "$out/embree4.json" || true)
[[ "$version" == *'"4.'* ]] || die "--stats does not report Embree 4: $version"
(cd "$ROOT" && ./target/debug/embrace render "${SCENE_ARGS[@]}" -o "$out/host.exr" --stats "$out/host.json")
host_version=$(grep -o '"embree_version": *"[^"]*"' "$out/host.json" || true)
cmp "$out/host.exr" "$out/embree4.exr" \
  || die "the Embree 4 render differs from this machine's ($host_version) render of: embrace render ${SCENE_ARGS[*]}"
say "passed in $(($(date +%s) - start)) s: $version renders byte-identical to $host_version (${SCENE_ARGS[*]})"
