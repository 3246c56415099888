// Imports of data no one here wrote: a TUM RGB-D folder written by the test from the sample
// recording gives the same frames and fits that match the recorded ground truth; PLY clouds
// with and without colour; and bad input, each refused naming the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "datasets/dataset.h"
#include "datasets/import.h"
#include "perception/pipeline.h"

namespace cropsim::datasets {
namespace {

namespace fs = std::filesystem;
const std::string kSample = std::string(CROPSIM_SOURCE_DIR) + "/datasets/samples/lab-perceived";

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("cropsim-import-test-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Writes a TUM RGB-D folder from a dataset's frames: depth at 5000 units per metre, RGB
/// 5 ms after each depth image, the poses in groundtruth.txt as tx ty tz qx qy qz qw.
void WriteTum(const Dataset& d, const fs::path& dir, bool with_truth) {
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  std::ofstream rgb_txt(dir / "rgb.txt"), depth_txt(dir / "depth.txt"), gt(dir / "groundtruth.txt");
  rgb_txt << "# color images\n# timestamp filename\n";
  depth_txt << "# depth maps\n# timestamp filename\n";
  gt << "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
  rgb_txt.precision(17);
  depth_txt.precision(17);
  gt.precision(17);
  for (size_t k = 0; k < d.frames.size(); ++k) {
    const DepthFrame& f = d.frames[k];
    const double t = 1305031102.0 + k;
    cv::Mat depth(f.height(), f.width(), CV_16UC1);
    for (int v = 0; v < f.height(); ++v)
      for (int u = 0; u < f.width(); ++u) {
        const float z = f.depth(u, v);
        depth.at<uint16_t>(v, u) =
            std::isfinite(z) ? static_cast<uint16_t>(std::lround(z * 5000)) : 0;
      }
    cv::Mat rgb(f.height(), f.width(), CV_8UC3, const_cast<uint8_t*>(f.rgb.data())), bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    const std::string name = std::to_string(t);
    ASSERT_TRUE(cv::imwrite((dir / "depth" / (name + ".png")).string(), depth));
    ASSERT_TRUE(cv::imwrite((dir / "rgb" / (name + ".png")).string(), bgr));
    depth_txt << t << " depth/" << name << ".png\n";
    rgb_txt << t + 0.005 << " rgb/" << name << ".png\n";
    const Eigen::Quaterniond q(f.X_WC.linear());
    const Eigen::Vector3d p = f.X_WC.translation();
    if (with_truth)
      gt << t - 0.003 << " " << p.x() << " " << p.y() << " " << p.z() << " " << q.x() << " "
         << q.y() << " " << q.z() << " " << q.w() << "\n";
  }
}

Eigen::Vector3d V(const nlohmann::json& j) {
  return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

/// Horizontal distance from p to the true stem axis polyline at p's height.
double StemDistance(const nlohmann::json& stem, const Eigen::Vector3d& p) {
  const auto& a = stem["axis_m"];
  for (size_t i = 0; i + 1 < a.size(); ++i) {
    const Eigen::Vector3d lo = V(a[i]), hi = V(a[i + 1]);
    // Consecutive segments share an end (two points at nearly one height): skip those pairs.
    if (hi.z() - lo.z() < 1e-4) continue;
    if ((p.z() >= lo.z() && p.z() <= hi.z()) || i + 2 == a.size()) {
      const double t = (p.z() - lo.z()) / (hi.z() - lo.z());
      return (lo + t * (hi - lo) - p).head<2>().norm();
    }
  }
  return 1e9;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TumImport, FramesAndFitsMatchTheSceneTheyCameFrom) {
  const Dataset sample = ReadDataset(kSample);
  ASSERT_FALSE(sample.frames.empty());
  const fs::path dir = TempDir("tum");
  WriteTum(sample, dir, true);
  ASSERT_TRUE(IsTumFolder(dir.string()));
  TumOptions o;
  o.intrinsics = sample.frames[0].intrinsics;
  const Dataset tum = ImportTum(dir.string(), o);
  ASSERT_EQ(tum.frames.size(), sample.frames.size());
  for (size_t k = 0; k < tum.frames.size(); ++k) {
    EXPECT_LT((tum.frames[k].X_WC.matrix() - sample.frames[k].X_WC.matrix()).norm(), 1e-9);
    EXPECT_EQ(tum.frames[k].rgb, sample.frames[k].rgb);
    // Depth quantised to 0.2 mm.
    double worst = 0;
    for (size_t i = 0; i < tum.frames[k].depth_m.size(); ++i) {
      const float a = tum.frames[k].depth_m[i], b = sample.frames[k].depth_m[i];
      if (std::isfinite(b) && b * 5000 < 65535) worst = std::max(worst, double(std::abs(a - b)));
    }
    EXPECT_LE(worst, 0.0001 + 1e-6);
  }
  // The fits on the imported frames, against the simulator's truth.
  perception::PipelineOptions po;
  po.stem_radius_min_m = sample.perception["stem_radius_min_m"];
  po.stem_radius_max_m = sample.perception["stem_radius_max_m"];
  po.depth_sigma_per_m2 = sample.perception["depth_sigma_per_m2"];
  po.seed = sample.perception["seed"];
  const perception::PerceivedScene scene = perception::Pipeline(po).Run(tum.frames);
  ASSERT_GE(scene.stems.size(), 1u);
  ASSERT_GE(scene.fruits.size(), 1u);
  const auto& truth = sample.ground_truth;
  for (const auto& f : scene.fruits) {
    double best = 1e9;
    for (const auto& t : truth["fruits"])
      best = std::min(best, (V(t["center_m"]) - f.p_W_center).norm());
    EXPECT_LT(best, 0.01) << "a fitted fruit is " << best << " m from every true fruit";
  }
  // The true stem is found (some fitted stem within 5 mm of its axis); at 0.2 mm depth
  // steps perception may add one spurious stem (a peduncle), which is printed.
  int matched = 0;
  for (const auto& s : scene.stems) {
    const Eigen::Vector3d p = s.AxisPointAtHeight(0.5 * (s.z_min_m + s.z_max_m));
    double best = 1e9;
    for (const auto& t : truth["stems"]) best = std::min(best, StemDistance(t, p));
    std::printf("fitted stem at (%.4f, %.4f, %.3f): %.2f mm from the nearest true axis\n", p.x(),
                p.y(), p.z(), 1000 * best);
    matched += best < 0.005;
  }
  EXPECT_GE(matched, 1);
  EXPECT_LE(scene.stems.size(), static_cast<size_t>(matched) + 1);
  fs::remove_all(dir);
}

TEST(TumImport, RefusesMissingPosesWrongSizesAndCorruptImages) {
  const Dataset sample = ReadDataset(kSample);
  const fs::path dir = TempDir("tum-bad");
  WriteTum(sample, dir, true);
  TumOptions o;
  o.intrinsics = sample.frames[0].intrinsics;
  // A pose 50 ms before the depth stamp: none within 20 ms.
  std::ofstream(dir / "groundtruth.txt") << "# timestamp tx ty tz qx qy qz qw\n"
                                         << "1305031101.95 0 0 0 0 0 0 1\n";
  EXPECT_NE(ErrorOf([&] { ImportTum(dir.string(), o); }).find("groundtruth.txt: no pose within"),
            std::string::npos);
  fs::remove(dir / "groundtruth.txt");
  CameraIntrinsics small = o.intrinsics;
  small.width = 320;
  small.cx = 159.5;
  TumOptions os = o;
  os.intrinsics = small;
  EXPECT_NE(ErrorOf([&] { ImportTum(dir.string(), os); }).find("but the intrinsics say 320x"),
            std::string::npos);
  // A truncated depth PNG.
  std::string first;
  for (const auto& e : fs::directory_iterator(dir / "depth")) first = e.path().string();
  const auto size = fs::file_size(first);
  fs::resize_file(first, size / 3);
  const std::string err = ErrorOf([&] { ImportTum(dir.string(), o); });
  EXPECT_NE(err.find(first + ": not a readable image"), std::string::npos) << err;
  fs::remove_all(dir);
}

TEST(PlyReader, ReadsAsciiAndBinaryWithAndWithoutColour) {
  const std::string ascii =
      "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 2\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n0.5 1 2 255 0 10\n-1 0.25 3 0 200 0\n3 0 1 1\n";
  const auto a = ParsePly(ascii, "a.ply");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_FLOAT_EQ(a[1].p.y(), 0.25f);
  EXPECT_TRUE(a[0].has_rgb);
  EXPECT_EQ(a[0].r, 255);
  EXPECT_EQ(a[1].g, 200);
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  const double v[6] = {1, 2, 3, 4, 5, 6};
  bin.append(reinterpret_cast<const char*>(v), sizeof v);
  const auto b = ParsePly(bin, "b.ply");
  ASSERT_EQ(b.size(), 2u);
  EXPECT_FLOAT_EQ(b[1].p.z(), 6.0f);
  EXPECT_FALSE(b[0].has_rgb);
  // Truncated body, no x/y/z, not PLY: each names the file.
  EXPECT_NE(ErrorOf([&] {
              ParsePly(bin.substr(0, bin.size() - 9), "t.ply");
            }).find("t.ply: the body ends at vertex 1 of 2"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ParsePly("ply\nformat ascii 1.0\nelement vertex 1\nproperty float u\nend_header\n1\n",
                       "u.ply");
            }).find("u.ply: the vertex element has no x, y and z"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParsePly("PCD\n", "n.ply"); }).find("n.ply: line 1: not a PLY file"),
            std::string::npos);
}

TEST(Intrinsics, FromTheCommandLineOrAFile) {
  const CameraIntrinsics K = ParseIntrinsicsArg("525,525,319.5,239.5,640,480");
  EXPECT_EQ(K.width, 640);
  EXPECT_DOUBLE_EQ(K.cy, 239.5);
  EXPECT_NE(ErrorOf([] { ParseIntrinsicsArg("525,525,319.5"); }).find("6 numbers"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseIntrinsicsArg("/nonexistent/k.json"); }).find("/nonexistent/k.json"),
            std::string::npos);
}

}  // namespace
}  // namespace cropsim::datasets
