#pragma once
// ROS messages for the bag tests (C++17: the ROS 1 message headers).
#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/PointField.h>

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace cropsim::datasets::test {

/// parent → child at stamp t: X maps the child's frame into the parent's.
inline geometry_msgs::TransformStamped Tf(const std::string& parent, const std::string& child,
                                          double t, const Eigen::Isometry3d& X) {
  geometry_msgs::TransformStamped m;
  m.header.frame_id = parent;
  m.header.stamp = ros::Time(t);
  m.child_frame_id = child;
  const Eigen::Quaterniond q(X.linear());
  m.transform.translation.x = X.translation().x();
  m.transform.translation.y = X.translation().y();
  m.transform.translation.z = X.translation().z();
  m.transform.rotation.x = q.x();
  m.transform.rotation.y = q.y();
  m.transform.rotation.z = q.z();
  m.transform.rotation.w = q.w();
  return m;
}

/// PointCloud2 fields: one FLOAT32 per name, 4 bytes apart.
inline std::vector<sensor_msgs::PointField> Float32Fields(const std::vector<std::string>& names) {
  std::vector<sensor_msgs::PointField> out;
  for (size_t i = 0; i < names.size(); ++i) {
    sensor_msgs::PointField pf;
    pf.name = names[i];
    pf.offset = static_cast<uint32_t>(4 * i);
    pf.datatype = sensor_msgs::PointField::FLOAT32;
    pf.count = 1;
    out.push_back(pf);
  }
  return out;
}

}  // namespace cropsim::datasets::test
