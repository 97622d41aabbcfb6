#!/usr/bin/env bash
# Builds and tests embrace against Embree 4 (Debian trixie's libembree-dev) in a debootstrap
# chroot, with this machine's Rust toolchain, cargo registry and this checkout bind-mounted into
# it. It is what a new user on trixie gets: the build takes cfg(embree4) and links libembree4.so.4.
#
# What it checks: the binary links libembree4.so.4; the Embree-facing tests pass there (the unit
# tests, accel::embree's version check among them; the backend cross-checks of tests/foundation.rs,
# rays and images against obvhs; tests/alpha.rs, whose cut-outs are Embree's geometry filter
# functions; or the cargo test arguments in EMBREE4_TESTS, e.g. adding --test cli --test fuzz
# --test partial, whose renders run on Embree by default); `--stats` reports embree_version 4.x; and a bundled scene
# renders the same EXR pixels and PNG bytes as the render of the same arguments by this machine's
# own build (Embree 3 on Debian bookworm; the EXR headers name the two Embree versions).
#
# Cached between runs: the chroot in $EMBREE4_CACHE (default /var/cache/embrace-embree4), made once
# with debootstrap, and its cargo target folder target/embree4 in this checkout, seeded from
# target/debug (the dependencies are the same crates built by the same compiler; only embrace
# itself, whose bindings come from the Embree headers, is built again).
#
# Needs root (debootstrap, chroot, mount) and, to make the chroot, a Debian mirror. It skips (exit
# 0, a line that starts with "test-embree4: SKIP:") when it is not root, when debootstrap cannot be
# installed or the mirror cannot be reached; EMBREE4_REQUIRED=1 turns a skip into a failure.
# Environment: EMBREE4_CACHE, DEBIAN_MIRROR (default http://deb.debian.org/debian), EMBREE4_SUITE
# (default trixie), EMBREE4_TESTS, EMBREE4_HOST_FEATURES (default obvhs: the features of this
# machine's build that seeds the chroot and renders the Embree 3 image; `make test-embree4` passes
# make test's, so that nothing is compiled again here), EMBREE4_REQUIRED.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd -P)"
CACHE="${EMBREE4_CACHE:-/var/cache/embrace-embree4}"
SUITE="${EMBREE4_SUITE:-trixie}"
MIRROR="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
TESTS="${EMBREE4_TESTS:---features obvhs --lib --test foundation --test alpha}"
CHROOT="$CACHE/$SUITE"
# The binary that renders, as the CLI tests build it (with the dependencies' features of a test
# build, so that it costs nothing after them; a plain cargo build would compile embrace again).
BIN_BUILD="--features obvhs --test cli"
HOST_FEATURES="${EMBREE4_HOST_FEATURES:-obvhs}"
TARGET="$ROOT/target/embree4"
# gcc and libc6-dev: rustc's linker; procps: the kill(1) that tests/partial.rs signals a render with;
# ca-certificates: apt over https mirrors.
PACKAGES=(libembree-dev libclang-dev pkg-config fonts-dejavu-core gcc libc6-dev procps ca-certificates)
# A bundled scene with the map it names, over several threads and four 64×64 EXR tiles (written
# in increasing order): any difference in the pixels is Embree's.
SCENE_ARGS=(scenes/studio.glb --width 128 --height 128 --spp 8 --seed 7 --backend embree --quiet)

now() { date +%s; }
START=$(now)
say() { echo "test-embree4: $*" >&2; }
die() {
  say "FAILED: $*"
  exit 1
}
skip() {
  if [ "${EMBREE4_REQUIRED:-0}" = 1 ]; then die "$* (EMBREE4_REQUIRED=1)"; fi
  say "SKIP: $*"
  exit 0
}

[ "$(id -u)" -eq 0 ] || skip "needs root (debootstrap, chroot and bind mounts), and this is uid $(id -u); run it with sudo -E env PATH=\"\$PATH\""
command -v cargo >/dev/null || die "cargo is not on the PATH"

# Retries a command that reaches the network: a mirror's hiccup must not fail the run.
retry() {
  local n
  for n in 1 2 3; do
    "$@" && return 0
    [ "$n" -lt 3 ] || break
    say "attempt $n of '$*' failed; retrying in $((n * 15)) s"
    sleep $((n * 15))
  done
  return 1
}

# Mounts under a folder (left by a run that was killed, or this run's), innermost first.
mounts_under() { awk -v p="$1/" 'index($2, p) == 1 { print $2 }' /proc/mounts | sort -r; }
unmount_under() {
  local m
  for m in $(mounts_under "$1"); do
    umount -l "$m" || die "cannot unmount $m"
  done
  # Bind mounts of this machine's folders are on the same file system, which rm
  # --one-file-system would not notice: nothing may be deleted while one is left.
  [ -z "$(mounts_under "$1")" ] || die "mounts are left under $1: $(mounts_under "$1" | tr '\n' ' ')"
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

unmount_under "$CHROOT"
unmount_under "$CHROOT.partial"

# 1. The chroot, made once: debootstrap into a scratch folder, moved into place only when complete,
#    so that an interrupted run never leaves a half-made chroot that looks ready.
if ! command -v debootstrap >/dev/null; then
  command -v apt-get >/dev/null || skip "debootstrap is not installed and there is no apt-get"
  export DEBIAN_FRONTEND=noninteractive
  if ! apt-get install -y -qq debootstrap >/dev/null 2>&1; then
    retry apt-get update -qq >/dev/null 2>&1 || true
    apt-get install -y -qq debootstrap >/dev/null 2>&1 || skip "apt-get cannot install debootstrap"
  fi
fi
if [ ! -e "$CHROOT/.embrace-ready" ]; then
  say "creating the $SUITE chroot in $CHROOT from $MIRROR (once; a few minutes)"
  mkdir -p "$CACHE"
  rm -rf --one-file-system "$CHROOT.partial" "$CHROOT"
  include=$(IFS=,; echo "${PACKAGES[*]}")
  make_chroot() {
    rm -rf --one-file-system "$CHROOT.partial"
    debootstrap --variant=minbase --include="$include" "$SUITE" "$CHROOT.partial" "$MIRROR" \
      >"$CACHE/debootstrap.log" 2>&1
  }
  if ! retry make_chroot; then
    tail -n 5 "$CACHE/debootstrap.log" >&2 || true
    unmount_under "$CHROOT.partial"
    rm -rf --one-file-system "$CHROOT.partial"
    skip "debootstrap of $SUITE from $MIRROR failed (log: $CACHE/debootstrap.log)"
  fi
  mv "$CHROOT.partial" "$CHROOT"
  touch "$CHROOT/.embrace-ready"
  say "chroot made in $(($(now) - START)) s ($(du -sh --one-file-system "$CHROOT" | cut -f1))"
fi
# A cached chroot made with fewer packages gets the missing ones.
if chroot "$CHROOT" dpkg-query -W -f='${Status}\n' "${PACKAGES[@]}" 2>/dev/null | grep -qv "install ok installed" \
  || [ "$(chroot "$CHROOT" dpkg-query -W -f='${Status}\n' "${PACKAGES[@]}" 2>/dev/null | wc -l)" -ne ${#PACKAGES[@]} ]; then
  cp /etc/resolv.conf "$CHROOT/etc/resolv.conf"
  retry chroot "$CHROOT" apt-get update -qq || skip "the chroot's apt-get update cannot reach its mirror"
  retry chroot "$CHROOT" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -o Dpkg::Use-Pty=0 "${PACKAGES[@]}" \
    || skip "the chroot's apt-get cannot install ${PACKAGES[*]}"
fi
embree=$(chroot "$CHROOT" dpkg-query -W -f='${Version}' libembree-dev)
say "chroot ready after $(($(now) - START)) s: $SUITE's libembree-dev $embree"

# 2. This machine's build of the same test profile: the seed of the chroot's target folder (its
#    dependencies), and the Embree 3 binary the render is compared with. After make test, with its
#    features, it is already built: cargo only links target/debug/embrace to it again.
t=$(now)
(cd "$ROOT" && cargo test --features "$HOST_FEATURES" --test cli --no-run --quiet)
if [ ! -d "$TARGET/debug/deps" ]; then
  mkdir -p "$TARGET/debug/deps"
  # The dependencies' libraries (lib*.rlib, lib*.rmeta, proc-macro lib*.so) and dep-info files
  # only: embrace's test executables are most of target/debug/deps and are built again anyway, so
  # copying them only costs disk (a CI machine ran out of it here).
  find "$ROOT/target/debug/deps" -maxdepth 1 -type f \( -name 'lib*' -o -name '*.d' \) \
    -exec cp -a -t "$TARGET/debug/deps" {} +
  cp -a "$ROOT/target/debug/build" "$ROOT/target/debug/.fingerprint" "$TARGET/debug/"
  # Not embrace itself: its bindings come from the headers, whose change cargo would not notice.
  cargo clean --manifest-path "$ROOT/Cargo.toml" --target-dir "$TARGET" -p embrace --quiet
fi
say "host build and seed: $(($(now) - t)) s (seed $(du -sh "$TARGET" | cut -f1); $(df -h --output=avail "$ROOT" | tail -n 1 | tr -d ' ') free)"

# 3. Mounts: the kernel's file systems, the toolchain, the checkout at its own path (so that
#    cargo's fingerprints match), and the shared assets when present.
CARGO_DIR="$(cd "${CARGO_HOME:-$HOME/.cargo}" && pwd -P)"
RUSTUP_DIR="${RUSTUP_HOME:-$HOME/.rustup}"
TOOLCHAIN="$(rustup show active-toolchain 2>/dev/null | cut -d' ' -f1 || true)"
mkdir -p "$CHROOT/proc"
mount -t proc proc "$CHROOT/proc"
MOUNTS+=("$CHROOT/proc")
bind /dev /dev
bind "$CARGO_DIR" "$CARGO_DIR"
if [ -d "$RUSTUP_DIR" ]; then
  RUSTUP_DIR="$(cd "$RUSTUP_DIR" && pwd -P)"
  bind "$RUSTUP_DIR" "$RUSTUP_DIR"
fi
bind "$ROOT" "$ROOT"
if [ -d "$ROOT/../shared/assets" ]; then
  bind "$(cd "$ROOT/../shared" && pwd -P)" "$(dirname "$ROOT")/shared"
fi

in_chroot() {
  chroot "$CHROOT" env -i HOME="$HOME" PATH="$CARGO_DIR/bin:/usr/local/bin:/usr/bin:/bin" \
    CARGO_HOME="$CARGO_DIR" RUSTUP_HOME="$RUSTUP_DIR" ${TOOLCHAIN:+RUSTUP_TOOLCHAIN=$TOOLCHAIN} \
    CARGO_TARGET_DIR="$TARGET" CARGO_TERM_COLOR=never LANG=C.UTF-8 \
    ${CARGO_INCREMENTAL:+CARGO_INCREMENTAL=$CARGO_INCREMENTAL} \
    bash -c "cd '$ROOT' && $1"
}

# 4. Build and test inside, offline: the registry is this machine's, already fetched.
t=$(now)
say "building and testing in the chroot: cargo test $TESTS"
log="$TARGET/test.log"
if ! in_chroot "cargo test --offline $TESTS" >"$log" 2>&1; then
  grep -E "^test .* FAILED|panicked|^error" "$log" | head -n 20 >&2 || true
  tail -n 15 "$log" >&2
  die "cargo test $TESTS failed against Embree $embree (log: $log)"
fi
results=$(awk '/^test result:/ { p += $4; f += $6; i += $8 } END { printf "%d passed, %d failed, %d ignored", p, f, i }' "$log")
# The seed works when embrace is the one crate compiled there.
compiled=$(grep -o '^ *Compiling [^ ]*' "$log" | awk '{ print $2 }' | sort -u | tr '\n' ' ' || true)
say "tests in the chroot: $results in $(($(now) - t)) s (compiled there: ${compiled:-nothing})"
in_chroot "cargo test --offline $BIN_BUILD --no-run --quiet"
bin="$TARGET/debug/embrace"
links=$(in_chroot "ldd '$bin'")
lib=$(grep -o 'libembree4\.so\.4 => [^ ]*' <<<"$links") || die "$bin does not link libembree4.so.4: $links"

# 5. The version it reports, and a render that must match this machine's.
out="$TARGET/check"
rm -rf "$out"
mkdir -p "$out"
in_chroot "'$bin' render ${SCENE_ARGS[*]} -o '$out/embree4.exr' --png '$out/embree4.png' --stats '$out/embree4.json'"
version=$(grep -o '"embree_version": *"[^"]*"' "$out/embree4.json" || true)
[[ "$version" == *'"4.'* ]] || die "--stats does not report Embree 4: $version"
(cd "$ROOT" && ./target/debug/embrace render "${SCENE_ARGS[@]}" -o "$out/host.exr" --png "$out/host.png" \
  --stats "$out/host.json")
host_version=$(grep -o '"embree_version": *"[^"]*"' "$out/host.json" || true)
# The EXRs' headers name their Embree versions: their pixels must agree (the image_digest example).
(cd "$ROOT" && cargo build --quiet --features "$HOST_FEATURES" --example image_digest)
pixels() { "$ROOT/target/debug/examples/image_digest" --pixels "$1" | cut -d' ' -f1; }
[ "$(pixels "$out/host.exr")" = "$(pixels "$out/embree4.exr")" ] \
  || die "the Embree 4 exr differs from this machine's ($host_version): embrace render ${SCENE_ARGS[*]}"
cmp "$out/host.png" "$out/embree4.png" \
  || die "the Embree 4 png differs from this machine's ($host_version): embrace render ${SCENE_ARGS[*]}"
say "passed in $(($(now) - START)) s: links $lib; $results; ${version//\"/} renders the EXR pixels and PNG bytes of ${host_version//\"/} (embrace render ${SCENE_ARGS[*]})"
