#!/usr/bin/env bash
# Regenerates the speed-versus-accuracy figures in docs/compare/ with `embrace compare`: three
# procedural scenes (examples/docs_scenes.rs), six methods, seven time budgets, 160×120 pixels.
# About five minutes on 2 cores, most of it the three 4096-spp references (cached in each
# output folder, so a rerun with the same settings skips them).
#
# Usage: scripts/make-docs.sh            (FEATURES="--no-default-features --features obvhs" without Embree)
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURES=${FEATURES:---features obvhs}
# shellcheck disable=SC2086 # FEATURES is a list of cargo flags
cargo build --release $FEATURES --bin embrace --example docs_scenes
work=target/docs-scenes
./target/release/examples/docs_scenes "$work"
bin=./target/release/embrace
hdri=../shared/assets/hdri

# The third-party maps when present, generated stand-ins otherwise (the README names which).
pick() { if [ -f "$hdri/$1" ]; then echo "$hdri/$1"; else echo "$2"; fi; }
sun=$(pick quarry_01_1k.hdr "$work/sun.hdr")
smooth=$(pick blouberg_sunrise_2_1k.hdr "$work/smooth.hdr")
real=$(pick venice_sunset_1k.hdr scenes/sky.hdr)

methods=bsdf/sobol,env/sobol,mis/sobol,mis-uncompensated/sobol,mis:3/sobol,mis/random,mis/stratified
if $bin render scenes/furnace.glb --backend obvhs --width 1 --height 1 --spp 1 -o "$work/probe.exr" --quiet 2>/dev/null &&
   $bin render scenes/furnace.glb --backend embree --width 1 --height 1 --spp 1 -o "$work/probe.exr" --quiet 2>/dev/null; then
  methods=$methods,mis/sobol/obvhs   # both backends compiled: the default (Embree) against obvhs
fi
common=(--width 160 --height 120 --times 0.02,0.05,0.1,0.2,0.5,1,2 --seeds 3 --reference-spp 4096
        --methods "$methods" --target-error 0.05 --quiet)

run() { # NAME MAP
  echo "make-docs: $1 under $2"
  $bin compare "$work/$1.glb" --env "$2" --out "docs/compare/$1" "${common[@]}"
  cat "docs/compare/$1/summary.csv"
}
run diffuse_sun "$sun"
run glossy "$smooth"
run sphere_ground "$real"
echo "make-docs: wrote docs/compare/{diffuse_sun,glossy,sphere_ground}"
