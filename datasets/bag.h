#pragma once
/// ROS 1 bags (Debian's rosbag_storage; every ROS include stays in bag.cpp): the topics of a
/// bag, and clouds or depth images placed in a chosen fixed frame through /tf and /tf_static
/// at each message's stamp. Every error is an InputError naming the file and what is wrong
/// (a missing topic, a cloud without x/y/z, a transform not available at a stamp, a corrupt
/// or truncated bag).
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "core/depth_frame.h"
#include "datasets/import.h"

namespace cropsim::datasets {

struct BagTopic {
  std::string topic, type;
  long messages = 0;
  std::vector<std::string> frames;  // header frame ids seen (clouds, images, camera info)
};
/// The topics, types, message counts and frames of a bag.
std::vector<BagTopic> BagInfo(const std::string& file);

struct BagOptions {
  std::string topic;                  // sensor_msgs/PointCloud2 or sensor_msgs/Image (depth)
  std::string camera_info_topic;      // images: sensor_msgs/CameraInfo (default: sibling
                                      // "camera_info" of the image topic)
  std::string fixed_frame = "world";  // W
  int index = 0;                      // which message of the topic (0: the first)
  double tf_tolerance_s = 0.05;       // a transform this far outside its samples still holds
};

/// A cloud from a bag, in the fixed frame, with the sensor's origin there.
struct BagCloud {
  std::vector<CloudPointRgb> points;  // in W
  Eigen::Vector3d origin_W = Eigen::Vector3d::Zero();
  bool has_rgb = false;
  double stamp_s = 0;
  std::string frame_id;
};
/// One bag, opened once: its structure is checked as it opens (a corrupt bag is refused
/// before rosbag reads it) and its /tf tree is read at most once, however many messages are
/// read from it. Every method throws InputError naming the file.
class Bag {
 public:
  explicit Bag(const std::string& file);
  ~Bag();
  Bag(Bag&&) noexcept;
  Bag& operator=(Bag&&) noexcept;
  /// Topics, types, counts and frames (reads every message: for `cropsim bag info`).
  std::vector<BagTopic> Info();
  /// The type of `topic` ("" if the bag has no such topic), from the connections alone.
  std::string TopicType(const std::string& topic) const;
  BagCloud Cloud(const BagOptions& options);
  /// A depth image (16UC1 in mm or 32FC1 in m) with its CameraInfo, as a frame with X_WC.
  DepthFrame Depth(const BagOptions& options);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One message from a bag opened for it alone.
BagCloud ReadBagCloud(const std::string& file, const BagOptions& options);
DepthFrame ReadBagDepth(const std::string& file, const BagOptions& options);

}  // namespace cropsim::datasets
