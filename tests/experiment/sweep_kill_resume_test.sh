#!/usr/bin/env bash
# A sweep killed with SIGKILL part-way and rerun ends with the same records as an
# uninterrupted run: same set, same contents, no duplicates.
set -euo pipefail
CROPSIM="$1"
HERE="$(cd "$(dirname "$0")" && pwd)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

"$CROPSIM" sweep smoke --out "$WORK/ref" --threads 2 --quiet >/dev/null
total=$(($(wc -l < "$WORK/ref/records.jsonl") - 1))

"$CROPSIM" sweep smoke --out "$WORK/killed" --threads 2 --quiet >/dev/null &
pid=$!
for _ in $(seq 600); do
  n=0
  [ -f "$WORK/killed/records.jsonl" ] && n=$(($(wc -l < "$WORK/killed/records.jsonl") - 1))
  [ "$n" -ge $((total / 3)) ] && break
  sleep 0.02
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
done_before=$(($(wc -l < "$WORK/killed/records.jsonl") - 1))
echo "killed after $done_before of $total records"
if [ "$done_before" -ge "$total" ]; then
  echo "FAIL: the sweep finished before it could be killed; the test proves nothing" >&2
  exit 1
fi
"$CROPSIM" sweep smoke --out "$WORK/killed" --threads 2 --quiet
/usr/bin/python3 "$HERE/compare_records.py" "$WORK/ref" "$WORK/killed"
