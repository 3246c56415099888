// The PCD and ROS bag readers under seeded mutations of valid files (byte flips, insertions,
// deletions, truncation, splices, header edits): every input either reads or throws InputError
// naming the file; nothing crashes. The default ctest run does CROPSIM_MUTATIONS (500) per
// seed file; tools/fuzz-readers runs as many as it is told. An input that crashes the process
// is written to $TMPDIR/cropsim-mutation-crash-{pcd,bag}.bin first.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "datasets/bag.h"
#include "datasets/import.h"
#include "mutation.h"
#include "perception/io.h"
#include "perception/pipeline.h"
#include "ros_messages.h"

namespace cropsim::datasets {
namespace {

namespace fs = std::filesystem;

long Count() { return test::MutationCount(500); }

struct Counts {
  long inputs = 0, read = 0, refused = 0;
};

class ReaderMutation : public ::testing::Test {
 protected:
  void SetUp() override {
    // A RAM folder where there is one: each input is written and read back as a file (on a
    // journalled disk that costs 2-3 times the parsing).
    std::error_code ec;
    const fs::path base = fs::is_directory("/dev/shm", ec) && !std::getenv("TMPDIR")
                              ? fs::path("/dev/shm")
                              : fs::temp_directory_path();
    dir_ = base / ("cropsim-mutation-" + std::to_string(::getpid()) + "-" +
                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    test::SaveInputOnCrash(test.find("Bag") != std::string::npos ? "bag" : "pcd");
  }
  void TearDown() override {
    test::CurrentInput(nullptr);
    fs::remove_all(dir_);
  }
  std::string File(const std::string& name) const { return (dir_ / name).string(); }
  static void Write(const std::string& file, const std::string& bytes) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  static std::string Slurp(const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  /// Mutates `seed_bytes` Count() times; `read(file)` must return or throw InputError.
  template <typename F>
  void Run(const std::string& seed_bytes, uint64_t seed, const std::string& file, F read,
           Counts* c) {
    test::Mutator m(seed);
    // PCL and rosbag print a line for most bad inputs: quiet while mutating.
    std::fflush(stderr);
    const int saved = ::dup(2), null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 2);
    for (long i = 0, n = Count(); i < n; ++i) {
      std::string input = m.Mutate(seed_bytes);
      HeaderEdit(&input, &m);
      test::CurrentInput(&input);
      Write(file, input);
      ++c->inputs;
      try {
        read(file);
        ++c->read;
      } catch (const InputError& e) {
        ++c->refused;
        // The message names the file.
        if (std::string(e.what()).find(file) == std::string::npos)
          ADD_FAILURE() << "the message does not name " << file << ": " << e.what();
      }
      test::CurrentInput(nullptr);
      if ((i + 1) % 50000 == 0) {  // progress of the long run
        std::printf("  seed %llu: %ld of %ld inputs, no crash\n",
                    static_cast<unsigned long long>(seed), i + 1, n);
        std::fflush(stdout);
      }
    }
    std::fflush(stderr);
    ::dup2(saved, 2);
    ::close(saved);
    ::close(null);
  }
  /// One in four inputs also gets a header line or number changed.
  static void HeaderEdit(std::string* s, test::Mutator* m) {
    if (m->Next() % 4) return;
    static const char* kNumbers[] = {"0",     "-1",         "1",          "3",   "7",
                                     "65536", "4294967297", "2147483647", "1e9", "x"};
    // Replace one run of digits in the first 400 bytes (a header count, size or stamp).
    const size_t end = std::min<size_t>(s->size(), 400);
    std::vector<size_t> starts;
    for (size_t i = 0; i < end; ++i)
      if (std::isdigit(static_cast<unsigned char>((*s)[i])) &&
          (i == 0 || !std::isdigit(static_cast<unsigned char>((*s)[i - 1]))))
        starts.push_back(i);
    if (starts.empty()) return;
    const size_t at = starts[m->Next() % starts.size()];
    size_t len = 0;
    while (at + len < s->size() && std::isdigit(static_cast<unsigned char>((*s)[at + len]))) ++len;
    s->replace(at, len, kNumbers[m->Next() % (sizeof kNumbers / sizeof *kNumbers)]);
  }
  fs::path dir_;
};

/// 12 points with colour: enough for perception's normals (k = 16 neighbours, ≥ 10 points).
std::vector<CloudPointRgb> Points() {
  std::vector<CloudPointRgb> pts;
  for (int i = 0; i < 12; ++i) {
    CloudPointRgb p;
    p.p = Eigen::Vector3f(0.5f + 0.01f * (i % 4), 0.01f * (i / 4), 1.0f + 0.002f * i);
    p.r = static_cast<uint8_t>(20 * i);
    p.g = 200;
    p.b = 30;
    p.has_rgb = true;
    pts.push_back(p);
  }
  return pts;
}

std::string PcdHeader(const char* data, int n) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\n"
         "SIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH " +
         std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) +
         "\nDATA " + data + "\n";
}

std::string AsciiPcd() {
  std::string s = PcdHeader("ascii", 12);
  for (const CloudPointRgb& p : Points()) {
    char line[128];
    std::snprintf(line, sizeof line, "%.4f %.4f %.4f %u\n", p.p.x(), p.p.y(), p.p.z(),
                  (unsigned(p.r) << 16) | (unsigned(p.g) << 8) | p.b);
    s += line;
  }
  return s;
}

/// binary_compressed by hand: fields one after another (all x, all y, ...), then LZF made of
/// literal runs only (a control byte c < 32 copies the next c + 1 bytes).
std::string CompressedPcd() {
  std::string raw;
  const auto pts = Points();
  for (int f = 0; f < 4; ++f)
    for (const CloudPointRgb& p : pts) {
      uint32_t v;
      if (f < 3) {
        const float x = p.p[f];
        std::memcpy(&v, &x, 4);
      } else {
        v = (uint32_t(p.r) << 16) | (uint32_t(p.g) << 8) | p.b;
      }
      raw.append(reinterpret_cast<const char*>(&v), 4);
    }
  std::string lzf;
  for (size_t at = 0; at < raw.size(); at += 32) {
    const size_t n = std::min<size_t>(32, raw.size() - at);
    lzf += static_cast<char>(n - 1);
    lzf += raw.substr(at, n);
  }
  std::string s = PcdHeader("binary_compressed", 12);
  const uint32_t sizes[2] = {static_cast<uint32_t>(lzf.size()), static_cast<uint32_t>(raw.size())};
  s.append(reinterpret_cast<const char*>(sizes), 8);
  return s + lzf;
}

TEST_F(ReaderMutation, PcdReaderReadsOrRefusesEveryInput) {
  const perception::PipelineOptions options;
  auto read = [&](const std::string& f) {
    perception::LoadPcdPoints(f, Eigen::Isometry3d::Identity(), options);
  };
  const std::string binary_file = File("seed-binary.pcd");
  WritePcdXyzRgb(Points(), Eigen::Vector3d::Zero(), binary_file);
  const std::string seeds[3] = {AsciiPcd(), Slurp(binary_file), CompressedPcd()};
  Counts c;
  for (int k = 0; k < 3; ++k) {
    const std::string f = File("seed.pcd");
    Write(f, seeds[k]);
    ASSERT_EQ(perception::LoadPcdPoints(f, Eigen::Isometry3d::Identity(), options).points.size(),
              12u)
        << "seed " << k << " does not read";
    Run(seeds[k], 10 + k, File("m.pcd"), read, &c);
  }
  std::printf(
      "pcd: %ld mutated inputs (ascii, binary, binary_compressed), %ld read, %ld refused, "
      "no crash\n",
      c.inputs, c.read, c.refused);
  EXPECT_EQ(c.read + c.refused, 3 * Count());
  EXPECT_GT(c.refused, 0);
}

tf2_msgs::TFMessage Tf(const std::string& parent, const std::string& child, double t, double x) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation().x() = x;
  tf2_msgs::TFMessage out;
  out.transforms.push_back(test::Tf(parent, child, t, X));
  return out;
}

/// A small bag: /tf_static, /tf, a 4 × 3 PointCloud2 (x y z rgb), a 4 × 3 32FC1 depth image
/// and its CameraInfo, all in camera_optical.
std::string WriteSeedBag(const std::string& file, uint32_t compression) {
  rosbag::Bag bag;
  bag.open(file, rosbag::bagmode::Write);
  bag.setCompression(static_cast<rosbag::compression::CompressionType>(compression));
  bag.setChunkThreshold(512);  // several chunks and index records
  bag.write("/tf_static", ros::Time(9), Tf("world", "rig", 0, 0.1));
  bag.write("/tf", ros::Time(9.5), Tf("rig", "camera_optical", 9.5, 0.2));
  sensor_msgs::PointCloud2 c;
  c.header.frame_id = "camera_optical";
  c.header.stamp = ros::Time(10);
  c.height = 3;
  c.width = 4;
  c.fields = test::Float32Fields({"x", "y", "z", "rgb"});
  c.point_step = 16;
  c.row_step = 64;
  c.data.resize(192);
  for (int i = 0; i < 12; ++i) {
    const float v[4] = {0.01f * i, 0.02f, 1.0f, 0};
    std::memcpy(c.data.data() + 16 * i, v, 16);
  }
  bag.write("/camera/points", ros::Time(10), c);
  sensor_msgs::Image image;
  image.header = c.header;
  image.width = 4;
  image.height = 3;
  image.encoding = "32FC1";
  image.step = 16;
  image.data.resize(48);
  for (int i = 0; i < 12; ++i) {
    const float z = 1.0f + 0.01f * i;
    std::memcpy(image.data.data() + 4 * i, &z, 4);
  }
  sensor_msgs::CameraInfo info;
  info.header = image.header;
  info.width = 4;
  info.height = 3;
  info.K = {5, 0, 1.5, 0, 5, 1, 0, 0, 1};
  bag.write("/camera/depth/image", ros::Time(10), image);
  bag.write("/camera/depth/camera_info", ros::Time(10), info);
  bag.write("/tf", ros::Time(10.5), Tf("rig", "camera_optical", 10.5, 0.2));
  bag.close();
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST_F(ReaderMutation, BagReaderReadsOrRefusesEveryInput) {
  auto read = [](const std::string& f) {
    // Each reader on its own: one refusing must not hide another's crash.
    int refused = 0;
    std::string first;
    auto attempt = [&](auto g) {
      try {
        g();
      } catch (const InputError& e) {
        if (!refused++) first = e.what();
      }
    };
    // One open as `cropsim perceive` does it: the structure checked once, then each reader.
    std::optional<Bag> bag;
    attempt([&] { bag.emplace(f); });
    if (bag) {
      attempt([&] { bag->Info(); });
      BagOptions o;
      o.topic = "/camera/points";
      attempt([&] { bag->TopicType(o.topic); });
      attempt([&] { bag->Cloud(o); });
      o.topic = "/camera/depth/image";
      attempt([&] { bag->Depth(o); });
    }
    if (refused) throw InputError(first);
  };
  Counts c;
  const uint32_t kinds[2] = {rosbag::compression::Uncompressed, rosbag::compression::LZ4};
  // rosbag loads its encryption plugin library for every bag it opens, and unloads it after:
  // one bag kept open keeps the library loaded, so that each open costs microseconds, not 25 ms.
  WriteSeedBag(File("keep.bag"), kinds[0]);
  rosbag::Bag keep(File("keep.bag"), rosbag::bagmode::Read);
  for (int k = 0; k < 2; ++k) {
    const std::string bytes = WriteSeedBag(File("seed" + std::to_string(k) + ".bag"), kinds[k]);
    ASSERT_NO_THROW(read(File("seed" + std::to_string(k) + ".bag"))) << "seed bag " << k;
    Run(bytes, 20 + k, File("m.bag"), read, &c);
  }
  std::printf("bag: %ld mutated inputs (uncompressed, lz4), %ld read, %ld refused, no crash\n",
              c.inputs, c.read, c.refused);
  EXPECT_EQ(c.read + c.refused, 2 * Count());
  EXPECT_GT(c.refused, 0);
}

// The input the mutation test found (seed 20, after 50 000 inputs): an index entry pointing
// past its chunk made rosbag read beyond its buffer and crash; now refused by name.
TEST(BagRegression, IndexEntryOutsideItsChunkIsRefused) {
  const std::string file =
      std::string(CROPSIM_SOURCE_DIR) + "/tests/datasets/data/mutated-index-past-chunk.bag";
  std::string message;
  try {
    BagInfo(file);
  } catch (const InputError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find(file + ": not a readable ROS 1 bag"), std::string::npos) << message;
  EXPECT_NE(message.find("index record"), std::string::npos) << message;
}

}  // namespace
}  // namespace cropsim::datasets
