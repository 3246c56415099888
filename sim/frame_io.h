#pragma once
/// Writing a DepthFrame for people and tools: 16-bit depth PNG in millimetres (0 = no
/// return), a colour-mapped depth PNG, the RGB and label PNGs, the organised cloud as a
/// binary PCD (readable by pcl_viewer) and the intrinsics and pose as JSON.
#include <string>

#include "core/depth_frame.h"

namespace cropsim::sim {

/// Writes depth.png, depth_color.png, rgb.png, labels.png, cloud.pcd (in W, the camera pose
/// as its VIEWPOINT) and camera.json into `dir` (created). `camera_json_extra` is a JSON
/// object text merged into camera.json (name, noise, seed...). Throws InputError if a file
/// cannot be written.
void WriteFrame(const DepthFrame& frame, const std::string& dir,
                const std::string& camera_json_extra = "{}");

/// Binary PCD of an organised cloud: fields x y z rgb label (rgb packed in a float, as PCL).
void WritePcd(const OrganisedCloud& cloud, const Eigen::Isometry3d& X_viewpoint,
              const std::string& file);

/// The RGB image of a frame as a PNG.
void WriteRgbPng(const DepthFrame& frame, const std::string& file);

}  // namespace cropsim::sim
