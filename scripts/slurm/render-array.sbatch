#!/usr/bin/env bash
# One task of a Slurm job array: renders its share of a render's samples as a partial file.
# merge.sbatch adds the parts up once every task has succeeded; submit.sh submits both.
#
#   SCENE=scene.glb SPP=1024 PARTS=parts sbatch --array=0-15 render-array.sbatch [render flags...]
#
# Task i of n renders samples floor(i*SPP/n)..floor((i+1)*SPP/n) with --partial: any split
# merges to the bytes of a one-process `embrace render --spp SPP`, so n need not divide SPP.
# A task that Slurm stops (scancel, preemption, time limit: SIGTERM first, SIGKILL after
# KillWait) finishes its block, writes its checkpoint and exits 143; when it is requeued
# (--requeue), it resumes from that checkpoint. Use a fresh PARTS folder for each render: a
# checkpoint of another render there is refused (exit 2).
#SBATCH --job-name=embrace-part
#SBATCH --cpus-per-task=1
#SBATCH --output=embrace-part-%A_%a.log
#SBATCH --requeue
set -euo pipefail
: "${SCENE:?set SCENE to the glTF file}"
: "${SPP:?set SPP to the total samples per pixel of the render}"
: "${PARTS:?set PARTS to a folder all tasks and the merge can reach}"
embrace=${EMBRACE:-embrace}
n=${SLURM_ARRAY_TASK_COUNT:?submit as a job array (sbatch --array=0-N)}
i=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
a=$((SPP * i / n))
b=$((SPP * (i + 1) / n))
if [ "$a" -ge "$b" ]; then
  echo "task $i of $n: no samples of $SPP"
  exit 0
fi
mkdir -p "$PARTS"
id=$(printf %05d "$i")
checkpoint=$PARTS/checkpoint-$id.part
resume=()
if [ -f "$checkpoint" ]; then resume=(--resume "$checkpoint"); fi
# exec: the render itself receives Slurm's signals.
exec "$embrace" render "$SCENE" --samples "$a..$b" --spp "$SPP" --partial "$PARTS/part-$id.part" \
  --checkpoint "$checkpoint" --threads "${SLURM_CPUS_PER_TASK:-1}" "${resume[@]}" "$@"
