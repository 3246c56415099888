#!/bin/sh
# The walls of docs/architecture.md, as the build enforces them: a module may only include what its
# row in the layout table allows. Fails naming every file and include that crosses a wall.
#   planning/, perception/: no Bullet (bt*.h, LinearMath/, BulletCollision/, ...) and no sim/
#   planning/: no PCL, OpenCV or OctoMap either
#   core/: nothing of planning/, sim/, perception/, datasets/, src/trial/, src/experiment/
#   core/, sim/, planning/, perception/, datasets/: nothing of src/ (trial, replay, experiment, cli)
#   perception/: no planning/ (the DistanceField seam is in core/)
#   src/experiment/: no sim/, planning/ or Bullet (it runs trials through the TrialWorker seam)
#   datasets/ and the trial's stages library (replay runs them without a world): no sim/, Bullet
#   Bullet-typed sim headers (plant_collision.h, plant_joint.h, plant_tree_solver.h) only inside sim/
#   planning/ik_internal.h only inside planning/, perception/pipeline_internal.h only inside
#   perception/
set -u
root=${1:?usage: include_walls_test.sh SOURCE_DIR}
cd "$root" || exit 2
status=0
bullet='#include *[<"](bullet/|bt[A-Z][A-Za-z]*\.h|LinearMath/|BulletCollision/|BulletDynamics/|btBulletDynamicsCommon\.h)'
check() {  # check FOLDER PATTERN WHY
  hits=$(grep -rnE "$2" "$1" --include='*.h' --include='*.hpp' --include='*.cpp' 2>/dev/null)
  if [ -n "$hits" ]; then
    echo "wall crossed ($3):"
    echo "$hits" | sed 's/^/  /'
    status=1
  fi
}
check planning "$bullet" "planning must run on a real robot: no Bullet"
check perception "$bullet" "perception must run on a real sensor: no Bullet"
check planning '#include *[<"](\.\./)*sim/' "planning must not include sim/"
check perception '#include *[<"](\.\./)*sim/' "perception must not include sim/"
check planning '#include *[<"](pcl/|opencv2/|octomap/)' "planning: no PCL, OpenCV or OctoMap"
check core '#include *[<"](\.\./)*(planning|sim|perception|datasets|trial|experiment)/' \
  "the core is below every module"
for dir in core sim planning perception datasets; do
  check "$dir" '#include *[<"](\.\./)*(src/|trial/|replay/|experiment/|cli/)' \
    "no folder below src/ includes from it"
done
check perception '#include *[<"](\.\./)*planning/' "perception never includes planning/"
check src/experiment '#include *[<"](\.\./)*(sim|planning)/' "the experiment runner must not reach sim/ or planning/"
check src/experiment "$bullet" "the experiment runner: no Bullet"
check datasets '#include *"sim/' "datasets is the format: no sim/"
check datasets "$bullet" "datasets: no Bullet"
check src/replay '#include *"sim/' "replay runs recorded frames without a world: no sim/"
check src/replay "$bullet" "replay: no Bullet"
for f in stages.cpp stages.h estimate_geometry.cpp perceived_estimate.cpp perceived_planning.cpp \
         perceived_planning.h; do
  check src/trial/$f '#include *"(sim|datasets)/' "the trial's stages library is Bullet-free"
  check src/trial/$f "$bullet" "the trial's stages library is Bullet-free"
done
for dir in planning perception src datasets bench; do
  check "$dir" '#include *[<"](\.\./)*sim/(plant_collision|plant_joint|plant_tree_solver|world_impl)\.h' \
    "Bullet-typed sim headers are private to sim/"
done
for dir in sim perception src datasets bench tests; do
  check "$dir" '#include *"planning/ik_internal\.h' "planning/ik_internal.h is private to planning/"
done
for dir in sim planning src datasets bench tests; do
  check "$dir" '#include *"perception/pipeline_internal\.h' \
    "perception/pipeline_internal.h is private to perception/"
done
[ $status -eq 0 ] && echo "include walls hold"
exit $status
