#!/usr/bin/env bash
# One shard of a cropsim sweep per Slurm array task. Submitted by tools/slurm/submit, which
# exports CROPSIM (the binary), EXPERIMENT (file or built-in name), OUT and SHARDS.
#SBATCH --job-name=cropsim-sweep
#SBATCH --output=%x-%A_%a.out
set -euo pipefail
: "${CROPSIM:?}" "${EXPERIMENT:?}" "${OUT:?}" "${SHARDS:?}"
i="${SLURM_ARRAY_TASK_ID:?not running as a Slurm array task}"
# A requeued or resubmitted task resumes its shard: the sweep skips finished trials.
exec "$CROPSIM" sweep "$EXPERIMENT" --out "$OUT/shard-$i" --shard "$i/$SHARDS" \
  --threads "${SLURM_CPUS_PER_TASK:-1}"
