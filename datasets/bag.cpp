#include "datasets/bag.h"

#include <geometry_msgs/TransformStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"

namespace cropsim::datasets {
namespace {

/// rosbag throws its own exceptions (and some std ones) on corrupt files: as InputError.
template <typename F>
auto Guard(const std::string& file, F f) -> decltype(f()) {
  try {
    return f();
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(file + ": not a readable ROS 1 bag (corrupt or truncated?): " + e.what());
  }
}

Eigen::Isometry3d ToIsometry(const geometry_msgs::Transform& t) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  if (!(q.norm() > 1e-6)) q = Eigen::Quaterniond::Identity();
  X.linear() = q.normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  return X;
}

std::string Strip(std::string f) {
  while (!f.empty() && f[0] == '/') f.erase(0, 1);
  return f;
}

/// The transforms of /tf (stamped) and /tf_static (always), child → parent.
class TfTree {
 public:
  void Add(const geometry_msgs::TransformStamped& t, bool is_static) {
    Edge& e = edges_[Strip(t.child_frame_id)];
    e.parent = Strip(t.header.frame_id);
    e.is_static = e.is_static || is_static;
    e.samples.emplace_back(t.header.stamp.toSec(), ToIsometry(t.transform));
  }
  void Sort() {
    for (auto& [child, e] : edges_)
      std::stable_sort(e.samples.begin(), e.samples.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
  }
  /// X_FS: frame S in fixed frame F at time t.
  Eigen::Isometry3d Lookup(const std::string& fixed, const std::string& frame, double t,
                           double tolerance, const std::string& file) const {
    const std::string F = Strip(fixed), S = Strip(frame);
    // Up from each frame to the root, composing child → parent.
    auto chain = [&](std::string f, std::vector<std::string>* names) {
      std::vector<Eigen::Isometry3d> X = {Eigen::Isometry3d::Identity()};
      names->push_back(f);
      for (int depth = 0; depth < 64; ++depth) {
        auto it = edges_.find(f);
        if (it == edges_.end()) break;
        // X_parent,start = X_parent,f * X_f,start.
        X.push_back(At(it->second, t, tolerance, f, file) * X.back());
        f = it->second.parent;
        names->push_back(f);
      }
      return X;
    };
    std::vector<std::string> up_s, up_f;
    const auto Xs = chain(S, &up_s), Xf = chain(F, &up_f);
    for (size_t i = 0; i < up_s.size(); ++i)
      for (size_t j = 0; j < up_f.size(); ++j)
        if (up_s[i] == up_f[j]) return Xf[j].inverse() * Xs[i];
    std::ostringstream m;
    m.precision(17);
    m << file << ": no transform from frame '" << S << "' to the fixed frame '" << F
      << "' in /tf and /tf_static at stamp " << t << " (known frames:";
    std::set<std::string> known;
    for (const auto& [child, e] : edges_) known.insert(child), known.insert(e.parent);
    for (const auto& k : known) m << " " << k;
    m << ")";
    throw InputError(m.str());
  }

 private:
  struct Edge {
    std::string parent;
    bool is_static = false;
    std::vector<std::pair<double, Eigen::Isometry3d>> samples;
  };
  static Eigen::Isometry3d At(const Edge& e, double t, double tol, const std::string& child,
                              const std::string& file) {
    if (e.is_static || e.samples.size() == 1) {
      if (!e.is_static && std::abs(e.samples[0].first - t) > tol) Fail(e, t, child, file);
      return e.samples.back().second;
    }
    const auto& s = e.samples;
    if (t < s.front().first - tol || t > s.back().first + tol) Fail(e, t, child, file);
    if (t <= s.front().first) return s.front().second;
    if (t >= s.back().first) return s.back().second;
    size_t k = 1;
    while (s[k].first < t) ++k;
    const double a = (t - s[k - 1].first) / std::max(1e-12, s[k].first - s[k - 1].first);
    const Eigen::Quaterniond q0(s[k - 1].second.linear()), q1(s[k].second.linear());
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = q0.slerp(a, q1).toRotationMatrix();
    X.translation() = (1 - a) * s[k - 1].second.translation() + a * s[k].second.translation();
    return X;
  }
  [[noreturn]] static void Fail(const Edge& e, double t, const std::string& child,
                                const std::string& file) {
    std::ostringstream m;
    m.precision(17);
    m << file << ": the transform " << e.parent << " -> " << child << " is not available at stamp "
      << t << " (/tf has it from " << e.samples.front().first << " to " << e.samples.back().first
      << ")";
    throw InputError(m.str());
  }
  std::map<std::string, Edge> edges_;
};

TfTree ReadTf(rosbag::Bag& bag) {
  TfTree tree;
  rosbag::View view(
      bag, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static", "tf", "tf_static"}));
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<tf2_msgs::TFMessage>();
    if (!msg) continue;
    const bool is_static = m.getTopic().find("tf_static") != std::string::npos;
    for (const auto& t : msg->transforms) tree.Add(t, is_static);
  }
  tree.Sort();
  return tree;
}

/// The index-th message of `topic`; throws naming the topics there are if it has none.
rosbag::MessageInstance NthMessage(rosbag::View& view, const std::string& file,
                                   const std::string& topic, int index,
                                   const std::vector<BagTopic>& topics) {
  int k = 0;
  for (const rosbag::MessageInstance& m : view)
    if (k++ == index) return m;
  std::ostringstream out;
  if (k == 0) {
    out << file << ": no topic '" << topic << "' (the bag has:";
    for (const auto& t : topics) out << " " << t.topic << " [" << t.type << "]";
    out << ")";
  } else {
    out << file << ": topic '" << topic << "' has " << k << " messages; index " << index
        << " does not exist";
  }
  throw InputError(out.str());
}

/// Message `index` of `topic` as a Msg; an error naming the file, topic and both types if it
/// is another type.
template <typename Msg>
boost::shared_ptr<Msg> ReadMessage(rosbag::Bag& bag, const std::string& file,
                                   const std::string& topic, int index,
                                   const std::vector<BagTopic>& topics, const char* type) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  const rosbag::MessageInstance m = NthMessage(view, file, topic, index, topics);
  auto msg = m.instantiate<Msg>();
  if (!msg)
    throw InputError(file + ": topic '" + topic + "' is " + m.getDataType() + ", expected " + type);
  return msg;
}

double FieldValue(const uint8_t* p, uint8_t datatype, bool big) {
  uint8_t b[8];
  const int n =
      datatype == sensor_msgs::PointField::FLOAT64                                              ? 8
      : datatype == sensor_msgs::PointField::INT8 || datatype == sensor_msgs::PointField::UINT8 ? 1
      : datatype == sensor_msgs::PointField::INT16 || datatype == sensor_msgs::PointField::UINT16
          ? 2
          : 4;
  for (int i = 0; i < n; ++i) b[i] = big ? p[n - 1 - i] : p[i];
  switch (datatype) {
    case sensor_msgs::PointField::FLOAT32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case sensor_msgs::PointField::FLOAT64: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
    case sensor_msgs::PointField::INT8:
      return static_cast<int8_t>(b[0]);
    case sensor_msgs::PointField::UINT8:
      return b[0];
    case sensor_msgs::PointField::INT16: {
      int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case sensor_msgs::PointField::UINT16: {
      uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case sensor_msgs::PointField::INT32: {
      int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    default: {
      uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
  }
}

}  // namespace

std::vector<BagTopic> BagInfo(const std::string& file) {
  return Guard(file, [&] {
    rosbag::Bag bag;
    bag.open(file, rosbag::bagmode::Read);
    std::map<std::string, BagTopic> topics;
    std::map<std::string, std::set<std::string>> frames;
    rosbag::View view(bag);
    for (const rosbag::MessageInstance& m : view) {
      BagTopic& t = topics[m.getTopic()];
      t.topic = m.getTopic();
      t.type = m.getDataType();
      ++t.messages;
      if (const auto c = m.instantiate<sensor_msgs::PointCloud2>())
        frames[t.topic].insert(c->header.frame_id);
      else if (const auto i = m.instantiate<sensor_msgs::Image>())
        frames[t.topic].insert(i->header.frame_id);
      else if (const auto ci = m.instantiate<sensor_msgs::CameraInfo>())
        frames[t.topic].insert(ci->header.frame_id);
      else if (const auto tf = m.instantiate<tf2_msgs::TFMessage>())
        for (const auto& x : tf->transforms)
          frames[t.topic].insert(x.header.frame_id + "->" + x.child_frame_id);
    }
    std::vector<BagTopic> out;
    for (auto& [name, t] : topics) {
      t.frames.assign(frames[name].begin(), frames[name].end());
      out.push_back(t);
    }
    return out;
  });
}

BagCloud ReadBagCloud(const std::string& file, const BagOptions& o) {
  const std::vector<BagTopic> topics = BagInfo(file);
  return Guard(file, [&] {
    rosbag::Bag bag;
    bag.open(file, rosbag::bagmode::Read);
    const TfTree tf = ReadTf(bag);
    const auto cloud = ReadMessage<sensor_msgs::PointCloud2>(bag, file, o.topic, o.index, topics,
                                                             "sensor_msgs/PointCloud2");
    const std::string where = file + ": " + o.topic + " message " + std::to_string(o.index);
    int ix = -1, iy = -1, iz = -1, irgb = -1;
    for (int i = 0; i < static_cast<int>(cloud->fields.size()); ++i) {
      const auto& f = cloud->fields[i];
      if (f.name == "x") ix = i;
      if (f.name == "y") iy = i;
      if (f.name == "z") iz = i;
      if (f.name == "rgb" || f.name == "rgba") irgb = i;
    }
    if (ix < 0 || iy < 0 || iz < 0) {
      std::string names;
      for (const auto& f : cloud->fields) names += " " + f.name;
      throw InputError(where + ": the cloud has no x, y and z fields (it has:" + names + ")");
    }
    const uint64_t n = static_cast<uint64_t>(cloud->width) * cloud->height;
    const auto& F = cloud->fields;
    for (int i : {ix, iy, iz, irgb}) {
      if (i < 0) continue;
      if (F[i].offset + 4 > cloud->point_step ||
          (F[i].datatype == sensor_msgs::PointField::FLOAT64 &&
           F[i].offset + 8 > cloud->point_step))
        throw InputError(where + ": field '" + F[i].name + "' lies outside point_step " +
                         std::to_string(cloud->point_step));
    }
    if (cloud->height > 0 &&
        (static_cast<uint64_t>(cloud->row_step) * cloud->height > cloud->data.size() ||
         static_cast<uint64_t>(cloud->point_step) * cloud->width > cloud->row_step))
      throw InputError(where + ": data holds " + std::to_string(cloud->data.size()) +
                       " bytes, fewer than width × height × point_step say");
    const double t = cloud->header.stamp.toSec();
    const Eigen::Isometry3d X_WS =
        tf.Lookup(o.fixed_frame, cloud->header.frame_id, t, o.tf_tolerance_s, file);
    BagCloud out;
    out.stamp_s = t;
    out.frame_id = cloud->header.frame_id;
    out.origin_W = X_WS.translation();
    out.has_rgb = irgb >= 0;
    out.points.reserve(n);
    for (uint32_t r = 0; r < cloud->height; ++r)
      for (uint32_t c = 0; c < cloud->width; ++c) {
        const uint8_t* p = cloud->data.data() + r * cloud->row_step + c * cloud->point_step;
        const Eigen::Vector3d q(FieldValue(p + F[ix].offset, F[ix].datatype, cloud->is_bigendian),
                                FieldValue(p + F[iy].offset, F[iy].datatype, cloud->is_bigendian),
                                FieldValue(p + F[iz].offset, F[iz].datatype, cloud->is_bigendian));
        if (!q.allFinite()) continue;
        CloudPointRgb point;
        point.p = (X_WS * q).cast<float>();
        if (irgb >= 0) {
          uint32_t packed;
          std::memcpy(&packed, p + F[irgb].offset, 4);
          point.r = (packed >> 16) & 0xFF;
          point.g = (packed >> 8) & 0xFF;
          point.b = packed & 0xFF;
          point.has_rgb = true;
        }
        out.points.push_back(point);
      }
    return out;
  });
}

DepthFrame ReadBagDepth(const std::string& file, const BagOptions& o) {
  const std::vector<BagTopic> topics = BagInfo(file);
  return Guard(file, [&] {
    rosbag::Bag bag;
    bag.open(file, rosbag::bagmode::Read);
    const TfTree tf = ReadTf(bag);
    const auto image =
        ReadMessage<sensor_msgs::Image>(bag, file, o.topic, o.index, topics, "sensor_msgs/Image");
    const std::string where = file + ": " + o.topic + " message " + std::to_string(o.index);
    std::string info_topic = o.camera_info_topic;
    if (info_topic.empty()) info_topic = o.topic.substr(0, o.topic.rfind('/') + 1) + "camera_info";
    const auto info = ReadMessage<sensor_msgs::CameraInfo>(bag, file, info_topic, 0, topics,
                                                           "sensor_msgs/CameraInfo");
    DepthFrame f;
    CameraIntrinsics& K = f.intrinsics;
    K.width = static_cast<int>(info->width);
    K.height = static_cast<int>(info->height);
    K.fx = info->K[0];
    K.fy = info->K[4];
    K.cx = info->K[2];
    K.cy = info->K[5];
    if (const std::string why = K.Validate(); !why.empty())
      throw InputError(file + ": " + info_topic + ": " + why);
    if (static_cast<int>(image->width) != K.width || static_cast<int>(image->height) != K.height)
      throw InputError(where + ": image is " + std::to_string(image->width) + "x" +
                       std::to_string(image->height) + " px but " + info_topic + " says " +
                       std::to_string(K.width) + "x" + std::to_string(K.height));
    const bool mm = image->encoding == "16UC1" || image->encoding == "mono16";
    if (!mm && image->encoding != "32FC1")
      throw InputError(where + ": encoding '" + image->encoding + "': expected 16UC1 or 32FC1");
    const int bpp = mm ? 2 : 4;
    if (image->step < static_cast<uint32_t>(bpp * K.width) ||
        static_cast<uint64_t>(image->step) * K.height > image->data.size())
      throw InputError(where + ": data holds " + std::to_string(image->data.size()) +
                       " bytes, fewer than step × height say");
    f.depth_m.resize(static_cast<size_t>(K.width) * K.height);
    const bool swap = image->is_bigendian != 0;
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const uint8_t* p = image->data.data() + v * image->step + u * bpp;
        const double d = FieldValue(
            p, mm ? sensor_msgs::PointField::UINT16 : sensor_msgs::PointField::FLOAT32, swap);
        const double z = mm ? d * 0.001 : d;
        f.depth_m[static_cast<size_t>(v) * K.width + u] =
            std::isfinite(z) && z > 0 ? static_cast<float>(z)
                                      : std::numeric_limits<float>::quiet_NaN();
      }
    f.time_s = image->header.stamp.toSec();
    f.X_WC = tf.Lookup(o.fixed_frame, image->header.frame_id, f.time_s, o.tf_tolerance_s, file);
    return f;
  });
}

}  // namespace cropsim::datasets
