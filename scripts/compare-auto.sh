#!/usr/bin/env bash
# Measures `--strategy auto --sampler auto` and `--noise-threshold` against the fixed methods with
# `embrace compare` (issue 17): the three docs scenes of scripts/make-docs.sh and the stability
# suite's two failure cases (plane_sun: a diffuse plane under a 2×2-texel sun, where bsdf fails;
# mirror: a near-mirror plane under a smooth sky, where env fails), 160×120, equal time budgets.
# Writes docs/compare-auto/SCENE/ (summary.csv, results.csv, charts, grid). About 15 minutes on
# 2 cores, the 2048-spp references included (cached in each folder).
#
# Usage: scripts/compare-auto.sh [SCENE...]   (default: all five; TARGET=0.01 sets --target-error)
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURES=${FEATURES:---features obvhs}
# shellcheck disable=SC2086 # FEATURES is a list of cargo flags
cargo build --release $FEATURES --bin embrace --example docs_scenes
work=target/docs-scenes
./target/release/examples/docs_scenes "$work" >/dev/null
bin=./target/release/embrace
hdri=../shared/assets/hdri
pick() { if [ -f "$hdri/$1" ]; then echo "$hdri/$1"; else echo "$2"; fi; }
declare -A map=(
  [diffuse_sun]=$(pick quarry_01_1k.hdr "$work/sun.hdr")
  [glossy]=$(pick blouberg_sunrise_2_1k.hdr "$work/smooth.hdr")
  [sphere_ground]=$(pick venice_sunset_1k.hdr scenes/sky.hdr)
  [plane_sun]=$work/small_sun.hdr
  [mirror]=$work/mirror_sky.hdr
)
methods=bsdf/sobol,env/sobol,mis/sobol,mis/random,mis/halton,mis/stratified,auto/auto,mis/sobol+adaptive
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(diffuse_sun glossy sphere_ground plane_sun mirror)
for s in "${scenes[@]}"; do
  echo "compare-auto: $s under ${map[$s]}"
  $bin compare "$work/$s.glb" --env "${map[$s]}" --out "docs/compare-auto/$s" --width 160 --height 120 \
    --times 0.02,0.05,0.1,0.2,0.5,1,2,4 --seeds 3 --reference-spp 2048 --methods "$methods" \
    --noise-threshold 0.02 --target-error "${TARGET:-0.01}" --quiet
  cat "docs/compare-auto/$s/summary.csv"
done
