#!/bin/bash
# gaitsynth workers as a Slurm job array (docs/scale-out.md): each array task is one
# `gaitsynth worker` on one node, taking jobs from the shared PostgreSQL queue until the task's
# time limit (or scancel). Submit, e.g. 32 tasks, at most 8 at once:
#
#   export GAITSYNTH_STORE='postgresql://gaitsynth:PASSWORD@db.cluster.internal:5432/gaitsynth'
#   sbatch --array=0-31%8 deploy/slurm/gaitsynth-workers.sbatch
#
# --signal=B:TERM@120 sends SIGTERM to this script 120 s before the time limit; it is passed on to
# the worker, which stops claiming, finishes or hands back its jobs and exits 0. A task killed at
# the limit anyway loses nothing: its leases expire and other workers redo those jobs.
#SBATCH --job-name=gaitsynth-worker
#SBATCH --cpus-per-task=4
#SBATCH --mem=2G
#SBATCH --time=04:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=gaitsynth-worker-%A_%a.log
set -euo pipefail
: "${GAITSYNTH_STORE:?export GAITSYNTH_STORE=postgresql://... before sbatch (it is passed on)}"
gaitsynth=${GAITSYNTH_BINARY:-gaitsynth}

"$gaitsynth" worker --store "$GAITSYNTH_STORE" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --name "slurm-${SLURM_ARRAY_JOB_ID:-0}-${SLURM_ARRAY_TASK_ID:-0}" --shutdown-grace 100 &
worker=$!
trap 'kill -TERM "$worker"' TERM INT
# wait returns early when the trap fires; wait again for the worker's own exit
wait "$worker" || true
wait "$worker"
