#!/usr/bin/env bash
# The Slurm path for real: a single-node cluster on localhost (munged, slurmctld, slurmd
# with a generated slurm.conf), the job array of tools/slurm/submit for the smoke
# experiment, the merge job, and a check that the merged records equal a local run.
# Where the daemons cannot start it says why and fails; it never skips.
set -euo pipefail
CROPSIM="$1"
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
WORK="$(mktemp -d /tmp/cropsim-slurm.XXXXXX)"
chmod 755 "$WORK"
cleanup() {
  "$ROOT/tools/slurm/local-cluster" stop "$WORK/cluster" || true
  rm -rf "$WORK"
}
trap cleanup EXIT

if [ "$(id -u)" -ne 0 ]; then
  echo "FAIL: slurmd must run as root to launch jobs; run this test as root (CI does)" >&2
  exit 1
fi
conf_line="$("$ROOT/tools/slurm/local-cluster" start "$WORK/cluster")" || {
  echo "FAIL: the local Slurm cluster could not start (see above)" >&2
  exit 1
}
export "${conf_line?}"
echo "cluster up: $(sinfo -h -o '%P %a %D %T %c CPUs')"

"$ROOT/tools/slurm/submit" smoke "$WORK/slurm" --shards 3 --cpus 1 --time 00:10:00 \
  --cropsim "$CROPSIM" --wait
"$CROPSIM" sweep smoke --out "$WORK/local" --threads 2 --quiet >/dev/null
/usr/bin/python3 "$HERE/compare_records.py" "$WORK/slurm/merged" "$WORK/local"
test -f "$WORK/slurm/merged/summary.md"
echo "slurm: 3 array tasks merged, records equal the local run"
