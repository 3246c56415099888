#!/usr/bin/env bash
# Merges the shards of a cropsim sweep and writes its report; runs after the array job.
#SBATCH --job-name=cropsim-merge
#SBATCH --output=%x-%j.out
set -euo pipefail
: "${CROPSIM:?}" "${OUT:?}" "${SHARDS:?}"
shards=()
for i in $(seq 0 $((SHARDS - 1))); do shards+=("$OUT/shard-$i"); done
"$CROPSIM" merge "${shards[@]}" --out "$OUT/merged"
"$CROPSIM" report "$OUT/merged"
