#!/usr/bin/env bash
# Submits a render as a Slurm job array of TASKS partial renders and the merge that depends on
# it; prints the two job ids.
#
#   scripts/slurm/submit.sh SCENE SPP TASKS OUT.exr [render flags...]
#
# The parts go to $PARTS (default: OUT.parts beside OUT.exr); set EMBRACE to the binary when it
# is not on the nodes' PATH. Every path must be one the nodes can reach (a shared file system).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [ $# -lt 4 ]; then
  echo "usage: $0 SCENE SPP TASKS OUT.exr [render flags...]" >&2
  exit 2
fi
scene=$1 spp=$2 tasks=$3 output=$4
shift 4
export SCENE=$scene SPP=$spp PARTS=${PARTS:-${output%.exr}.parts} OUTPUT=$output
array=$(sbatch --parsable --array=0-$((tasks - 1)) "$here/render-array.sbatch" "$@")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes "$here/merge.sbatch")
echo "$array ${merge%%;*}"
