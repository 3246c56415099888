#!/usr/bin/python3
"""Compares the trial records of two sweep output folders, order aside.
Wall-clock timings (record.timings_s) are the only part allowed to differ.
Usage: compare_records.py DIR_A DIR_B; exit 0 when equal, 1 with the first difference."""
import json
import sys


def load(d):
    trials = {}
    with open(f"{d}/records.jsonl") as f:
        lines = f.read().split("\n")
    if lines[-1] != "":
        sys.exit(f"{d}/records.jsonl: the last line is cut short")
    for line in lines[1:-1]:
        t = json.loads(line)
        t["record"].pop("timings_s", None)
        k = t["index"]
        if k in trials:
            sys.exit(f"{d}: trial {k} appears twice")
        trials[k] = t
    return trials


a, b = load(sys.argv[1]), load(sys.argv[2])
if set(a) != set(b):
    sys.exit(f"different trial sets: {len(a)} vs {len(b)}; only in A: {sorted(set(a) - set(b))[:10]}"
             f", only in B: {sorted(set(b) - set(a))[:10]}")
for k in sorted(a):
    if a[k] != b[k]:
        sys.exit(f"trial {k} differs:\n{json.dumps(a[k], sort_keys=True)}\n{json.dumps(b[k], sort_keys=True)}")
print(f"{len(a)} records equal")
