#!/usr/bin/env bash
# The sweep as a user runs it, with the real trial pipeline: 1 thread and 2 threads, and two
# shards merged, give identical records; bad input is refused with a clear message and
# nothing already written is lost.
set -euo pipefail
CROPSIM="$1"
HERE="$(cd "$(dirname "$0")" && pwd)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# expect_error EXPECTED_TEXT COMMAND...: exit code 2 and EXPECTED_TEXT on stderr.
expect_error() {
  local want="$1"; shift
  local rc=0
  "$@" >"$WORK/out.txt" 2>"$WORK/err.txt" || rc=$?
  [ "$rc" -eq 2 ] || fail "'$*' exited $rc, expected 2; stderr: $(cat "$WORK/err.txt")"
  grep -qF -- "$want" "$WORK/err.txt" || fail "'$*': stderr lacks '$want': $(cat "$WORK/err.txt")"
  echo "refused as expected: $(head -c 200 "$WORK/err.txt")"
}

"$CROPSIM" sweep smoke --out "$WORK/t1" --threads 1 --quiet >/dev/null
"$CROPSIM" sweep smoke --out "$WORK/t2" --threads 2 --quiet >/dev/null
/usr/bin/python3 "$HERE/compare_records.py" "$WORK/t1" "$WORK/t2"
"$CROPSIM" sweep smoke --out "$WORK/s0" --shard 0/2 --threads 1 --quiet >/dev/null
"$CROPSIM" sweep smoke --out "$WORK/s1" --shard 1/2 --threads 1 --quiet >/dev/null
"$CROPSIM" merge "$WORK/s0" "$WORK/s1" --out "$WORK/merged" >/dev/null
/usr/bin/python3 "$HERE/compare_records.py" "$WORK/t1" "$WORK/merged"

# One trial of a sweep rerun alone reproduces its record.
"$CROPSIM" trial --from "$WORK/t1" --index 5 --no-timings > "$WORK/one.json"
/usr/bin/python3 - "$WORK/t1" "$WORK/one.json" <<'PY'
import json, sys
rec = [json.loads(l) for l in open(sys.argv[1] + "/records.jsonl").read().splitlines()[1:]]
want = next(t["record"] for t in rec if t["index"] == 5)
want.pop("timings_s", None)
got = json.loads(open(sys.argv[2]).read().splitlines()[0])
assert got == want, f"trial 5 rerun differs:\n{got}\n{want}"
print("trial --from --index reproduces the record")
PY

cat > "$WORK/bad-path.yaml" <<'YAML'
name: bad-path
factors:
  - {path: planner.nmae, levels: [heuristic]}
YAML
expect_error "planner.nmae" "$CROPSIM" sweep "$WORK/bad-path.yaml" --out "$WORK/bad"
[ ! -e "$WORK/bad/records.jsonl" ] || fail "a refused sweep wrote records"
cat > "$WORK/empty.yaml" <<'YAML'
name: empty
factors:
  - {path: planner.name, levels: []}
YAML
expect_error "factors[0].levels" "$CROPSIM" sweep "$WORK/empty.yaml" --out "$WORK/bad"
expect_error "--shard '2/2'" "$CROPSIM" sweep smoke --out "$WORK/bad" --shard 2/2
expect_error "--shard '1-2'" "$CROPSIM" sweep smoke --out "$WORK/bad" --shard 1-2
cat > "$WORK/other.yaml" <<'YAML'
name: other
trials_per_cell: 1
factors:
  - {path: planner.name, levels: [straight]}
YAML
before="$(sha256sum "$WORK/t1/records.jsonl")"
expect_error "another experiment" "$CROPSIM" sweep "$WORK/other.yaml" --out "$WORK/t1"
[ "$(sha256sum "$WORK/t1/records.jsonl")" = "$before" ] || fail "a refused sweep changed the records"
expect_error "overlapping" "$CROPSIM" merge "$WORK/s0" "$WORK/s0" --out "$WORK/m2"
expect_error "missing" "$CROPSIM" merge "$WORK/s0" --out "$WORK/m3"
echo "sweep CLI: all checks passed"
