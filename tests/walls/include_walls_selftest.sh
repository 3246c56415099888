#!/bin/sh
# The wall check can fail: a tree whose planning/ includes Bullet and whose src/experiment/
# includes planning/ must be refused, naming both files.
set -u
check=${1:?usage: include_walls_selftest.sh CHECK_SCRIPT}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/planning" "$tmp/src/experiment" "$tmp/perception" "$tmp/src/core"
printf '#include <btBulletDynamicsCommon.h>\n' > "$tmp/planning/bad.cpp"
printf '#include "planning/ik.h"\n' > "$tmp/src/experiment/bad.cpp"
out=$("$check" "$tmp" 2>&1) && { echo "the check passed a tree that crosses walls"; exit 1; }
echo "$out" | grep -q "planning/bad.cpp" || { echo "not named: planning/bad.cpp"; echo "$out"; exit 1; }
echo "$out" | grep -q "src/experiment/bad.cpp" || { echo "not named: src/experiment/bad.cpp"; exit 1; }
echo "the wall check refuses crossings"
