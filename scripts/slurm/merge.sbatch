#!/usr/bin/env bash
# The merge job: adds up the parts render-array.sbatch wrote into one EXR (and its stats).
# Submit it with --dependency=afterok:ARRAY_JOB_ID so that it runs once every task succeeded.
#
#   PARTS=parts OUTPUT=out.exr sbatch --dependency=afterok:1234 merge.sbatch [merge flags...]
#SBATCH --job-name=embrace-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=embrace-merge-%j.log
set -euo pipefail
: "${PARTS:?set PARTS to the folder of the parts}"
: "${OUTPUT:?set OUTPUT to the merged EXR}"
embrace=${EMBRACE:-embrace}
exec "$embrace" merge "$PARTS"/part-*.part -o "$OUTPUT" --stats "${OUTPUT%.exr}.json" "$@"
