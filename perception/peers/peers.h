#pragma once
/// Peers for `cropsim bench perception`, given the same points as our pipeline (in W, with
/// its colour classes; thinned by the same voxels): PCL's own recipe (normals by
/// NormalEstimation, SACSegmentationFromNormals with SACMODEL_CYLINDER as in PCL's
/// cylinder-segmentation tutorial, SACMODEL_SPHERE for fruits) and CGAL's Efficient RANSAC
/// shape detection (cylinders and spheres, on our normals). Both return a PerceivedScene:
/// single-piece stems, spherical fruits, each fruit associated with the nearest stem axis at
/// its height (the peers have no association of their own).
#include <vector>

#include "perception/perceived_scene.h"
#include "perception/pipeline.h"

namespace cropsim::perception::peers {

/// The stem and fruit candidate points both peers get: green points (thinned by
/// options.stem_voxel_m) and fruit points (thinned by options.fruit_voxel_m).
struct PeerInput {
  std::vector<SurfacePoint> stem_points;
  std::vector<SurfacePoint> fruit_points;
};
PeerInput MakePeerInput(const std::vector<SurfacePoint>& points, const PipelineOptions& options);

PerceivedScene PclRecipe(const PeerInput& input, const PipelineOptions& options, uint64_t seed);
PerceivedScene CgalEfficientRansac(const PeerInput& input, const PipelineOptions& options,
                                   uint64_t seed);

/// Nearest stem axis at the fruit's height, within a peduncle's reach (confidence 1 or 0).
void AssociateNearest(const PipelineOptions& options, PerceivedScene* scene);

}  // namespace cropsim::perception::peers
