#!/usr/bin/env bash
# Renders one matrix of small images with two embrace binaries and checks that every output
# (EXR, variance EXR, PNG) is the same image: for refactors that must not change a bit.
#
# "The same image" is SPEC section 8's: every channel's pixels bit for bit, and the embrace.*
# header attributes but embrace.command and embrace.seconds (which differ from run to run, so
# the EXR bytes do too). The digests come from `cargo run --example image_digest` of this
# checkout (built once, first); PNGs and other files are compared by their bytes. A binary from
# before the header attributes writes none: against a newer one, every EXR differs in them.
#
# Usage: scripts/same-images.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# The matrix: the bundled scenes (studio, furnace) and the procedural mesh of `embrace bench`
# (written by OLD_BINARY into WORK_DIR) × both backends × bsdf/env/mis/mis-balance × the five
# samplers and sobol --no-scramble; then studio under a lat-long map, each angular probe and a
# generated cube cross (the shared maps in ../shared/assets/hdri when present) × the strategies ×
# two samplers × both backends; then odd sizes, depths, seeds, rotations and scales; then --time
# renders of NEW_BINARY against OLD_BINARY's --spp render of the count they reached.
# Both binaries must be built with both backends (`--features obvhs`).
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
mkdir -p "$work"
cd "$(dirname "$0")/.."
root=$PWD
cargo build --quiet --features obvhs --example image_digest
digest="$root/target/debug/examples/image_digest"
# same A B: whether files A and B hold the same image.
same() {
  [ "$("$digest" "$1" | cut -d' ' -f1)" = "$("$digest" "$2" | cut -d' ' -f1)" ]
}
hdri=$root/../shared/assets/hdri

# The procedural bench mesh (1M triangles), as `embrace bench` writes it.
(cd "$work" && TMPDIR=$work "$old" bench --triangles 1000000 --side 16 --repeats 1 --image 8 --spp 1 \
  --uniform-env --json >/dev/null)
bench=$(ls "$work"/embrace-bench-*.glb)

# A 4:3 cube cross (S = 32) with a smooth sky and a bright spot, as flat RGBE.
python3 - "$work/cross.hdr" <<'EOF'
import math, sys
w, h = 128, 96
rows = []
for y in range(h):
    for x in range(w):
        r, g, b = 0.3 + 0.7 * x / w, 0.5, 0.2 + 0.8 * y / h
        if (x - 50) ** 2 + (y - 40) ** 2 < 9:
            r, g, b = 200.0, 180.0, 150.0
        m = max(r, g, b)
        e = math.floor(math.log2(m)) + 1
        s = 256.0 / 2.0 ** e
        rows.append(bytes([int(r * s), int(g * s), int(b * s), e + 128]))
with open(sys.argv[1], "wb") as f:
    f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (h, w))
    f.write(b"".join(rows))
EOF

pass=0
fail=0
case_no=0
# check NAME ARGS...: renders with both binaries and compares every output.
check() {
  local name=$1
  shift
  case_no=$((case_no + 1))
  local d="$work/case$case_no"
  mkdir -p "$d/old" "$d/new"
  (cd "$d/old" && "$old" render "$@" -o out.exr --variance var.exr --png out.png --quiet)
  (cd "$d/new" && "$new" render "$@" -o out.exr --variance var.exr --png out.png --quiet)
  local alike=1
  for f in out.exr var.exr out.png; do
    same "$d/old/$f" "$d/new/$f" || alike=0
  done
  if [ $alike = 1 ]; then
    pass=$((pass + 1))
    rm -rf "$d"
  else
    fail=$((fail + 1))
    echo "DIFFERENT: $name ($d)"
  fi
}

strategies=("--strategy bsdf" "--strategy env" "--strategy mis" "--strategy mis --mis balance")
samplers=("--sampler random" "--sampler stratified" "--sampler nrooks" "--sampler halton" "--sampler sobol"
          "--sampler sobol --no-scramble")
for scene in "$root/scenes/studio.glb" "$root/scenes/furnace.glb" "$bench"; do
  for backend in embree obvhs; do
    for st in "${strategies[@]}"; do
      for sa in "${samplers[@]}"; do
        # shellcheck disable=SC2086 # the strategy and sampler are lists of flags
        check "$(basename "$scene") $backend $st $sa" "$scene" --backend $backend $st $sa \
          --width 64 --height 64 --spp 4 --threads 2
      done
    done
  done
done

maps=()
if [ -f "$hdri/quarry_01_1k.hdr" ]; then maps+=("--env $hdri/quarry_01_1k.hdr"); fi
for p in "$hdri"/probes/*.hdr; do
  if [ -f "$p" ]; then maps+=("--env $p --env-mapping angular"); fi
done
maps+=("--env $work/cross.hdr --env-mapping cube" "--env $root/scenes/sky.hdr")
for map in "${maps[@]}"; do
  for backend in embree obvhs; do
    for st in "${strategies[@]}"; do
      for sa in "--sampler sobol" "--sampler stratified"; do
        # shellcheck disable=SC2086
        check "studio $map $backend $st $sa" "$root/scenes/studio.glb" $map --backend $backend $st $sa \
          --width 48 --height 32 --spp 16 --threads 2
      done
    done
  done
done

# Partial tiles, odd counts, other depths, seeds, rotations, scales, thread counts.
check "40x24 13 spp" "$root/scenes/studio.glb" --width 40 --height 24 --spp 13 --sampler stratified
check "33x17 depth 3 seed 7" "$root/scenes/studio.glb" --width 33 --height 17 --spp 5 --max-depth 3 --seed 7
check "rotate scale" "$root/scenes/studio.glb" --width 32 --height 32 --spp 4 --env-rotate 30 --env-scale 2.5
check "threads 1" "$root/scenes/studio.glb" --width 32 --height 32 --spp 8 --threads 1
check "camera 0" "$root/scenes/studio.glb" --width 20 --height 30 --spp 3 --camera 0
check "1x1" "$root/scenes/furnace.glb" --width 1 --height 1 --spp 1

# --time renders: the image of the count reached equals the old binary's --spp render of it.
for sa in sobol random halton stratified nrooks; do
  case_no=$((case_no + 1))
  d="$work/case$case_no"
  mkdir -p "$d"
  (cd "$d" && "$new" render "$root/scenes/studio.glb" --width 32 --height 24 --sampler $sa --time 0.2 \
    -o time.exr --stats time.json --quiet)
  n=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["spp"])' "$d/time.json")
  if [ "$sa" = stratified ] || [ "$sa" = nrooks ]; then
    # Their strata are built for sets of 16 under --time: only one set equals --spp 16.
    (cd "$d" && "$old" render "$root/scenes/studio.glb" --width 32 --height 24 --sampler $sa --time 0.000001 \
      -o old.exr --quiet)
    (cd "$d" && "$new" render "$root/scenes/studio.glb" --width 32 --height 24 --sampler $sa --time 0.000001 \
      -o time.exr --quiet)
  else
    (cd "$d" && "$old" render "$root/scenes/studio.glb" --width 32 --height 24 --sampler $sa --spp "$n" \
      -o old.exr --quiet)
  fi
  if same "$d/time.exr" "$d/old.exr"; then
    pass=$((pass + 1))
    rm -rf "$d"
  else
    fail=$((fail + 1))
    echo "DIFFERENT: --time $sa reached $n spp ($d)"
  fi
done

echo "same-images: $pass identical, $fail different (of $case_no cases)"
[ $fail = 0 ]
