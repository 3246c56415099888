// The manifest and PLY readers under seeded mutations of valid inputs: every input either
// parses or throws InputError; nothing crashes (run under ASan in CI). The default ctest run
// does CROPSIM_MUTATIONS (20 000) per reader; the `datasets_mutation_long` target a million.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "datasets/dataset.h"
#include "datasets/import.h"
#include "mutation.h"

namespace cropsim::datasets {
namespace {

long Count() {
  const char* env = std::getenv("CROPSIM_MUTATIONS");
  return env ? std::atol(env) : 20000;
}

std::string Slurp(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <typename F>
void Mutations(const std::string& seed_input, uint64_t seed, F parse, long* parsed, long* refused) {
  test::Mutator m(seed);
  for (long i = 0, n = Count(); i < n; ++i) {
    const std::string input = m.Mutate(seed_input);
    try {
      parse(input);
      ++*parsed;
    } catch (const InputError&) {
      ++*refused;
    }
  }
}

TEST(Mutation, ManifestReaderParsesOrRefusesEveryInput) {
  const std::string manifest =
      Slurp(std::string(CROPSIM_SOURCE_DIR) + "/datasets/samples/lab-perceived/manifest.json");
  ASSERT_NO_THROW(ParseManifest(manifest, "manifest.json"));
  long parsed = 0, refused = 0;
  Mutations(
      manifest, 1, [](const std::string& s) { ParseManifest(s, "m.json"); }, &parsed, &refused);
  std::printf("manifest: %ld mutated inputs, %ld parsed, %ld refused, no crash\n", Count(), parsed,
              refused);
  EXPECT_EQ(parsed + refused, Count());
  EXPECT_GT(refused, 0);
}

TEST(Mutation, PlyReaderParsesOrRefusesEveryInput) {
  std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 1 255 0 0\n1 0 1 0 255 0\n0 1 1 0 0 255\n3 0 1 2\n";
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  for (int k = 0; k < 3; ++k) {
    const float p[3] = {float(k), 1, 2};
    const unsigned char c[3] = {10, 20, 30};
    bin.append(reinterpret_cast<const char*>(p), 12);
    bin.append(reinterpret_cast<const char*>(c), 3);
  }
  bin += std::string("\x03\0\0\0\0\1\0\0\0\2\0\0\0", 13);
  long parsed = 0, refused = 0;
  for (const std::string* s : {&ascii, &bin}) {
    ASSERT_NO_THROW(ParsePly(*s, "p.ply"));
    Mutations(
        *s, s == &ascii ? 2 : 3, [](const std::string& x) { ParsePly(x, "p.ply"); }, &parsed,
        &refused);
  }
  std::printf("ply: %ld mutated inputs, %ld parsed, %ld refused, no crash\n", 2 * Count(), parsed,
              refused);
  EXPECT_EQ(parsed + refused, 2 * Count());
}

}  // namespace
}  // namespace cropsim::datasets
