#!/bin/sh
# The build's walls fail when crossed: (1) cmake/walls.cmake stops a configure in which
# planning links Bullet through sim, and passes the same project without that link; (2) a
# private header (sim/plant_joint.h, planning/ik_internal.h) stops at its wall's #error when
# compiled outside its module (the module's own sources pass, or the build would fail).
set -u
src=${1:?usage: link_walls_selftest.sh SOURCE_DIR CXX BULLET_INCLUDE_DIR}
cxx=${2:?}
bullet=${3:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cmake -S "$src/tests/walls/link_selftest" -B "$tmp/ok" -DCROPSIM_SOURCE_DIR="$src" >"$tmp/ok.log" 2>&1 ||
  fail "a project without the crossing link was refused: $(cat "$tmp/ok.log")"
if cmake -S "$src/tests/walls/link_selftest" -B "$tmp/cross" -DCROPSIM_SOURCE_DIR="$src" \
     -DWALLS_SELFTEST_CROSS=ON >"$tmp/cross.log" 2>&1; then
  fail "planning linking Bullet through sim was accepted"
fi
grep -q "include wall: cropsim_planning links cropsim_bullet" "$tmp/cross.log" ||
  fail "the refusal does not name the crossing: $(cat "$tmp/cross.log")"
probe() {  # probe HEADER: outside its module it must stop at the wall's #error
  echo "#include \"$1\"" >"$tmp/probe.cpp"
  if "$cxx" -std=c++20 -fsyntax-only -Wfatal-errors -DBT_USE_DOUBLE_PRECISION -I"$src/src" \
       -I"$src" -isystem "$bullet" -isystem /usr/include/eigen3 "$tmp/probe.cpp" \
       >"$tmp/probe.log" 2>&1; then
    fail "$1 compiled outside its module"
  fi
  grep -q "$1 is private to" "$tmp/probe.log" || fail "$1: not refused by the wall: $(head -5 "$tmp/probe.log")"
}
probe sim/plant_collision.h
probe sim/plant_joint.h
probe sim/plant_tree_solver.h
probe planning/ik_internal.h
echo "link and private-header walls hold"
