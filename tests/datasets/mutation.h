#pragma once
// Seeded mutations of a valid input (byte flips, insertions, deletions, truncation, splices of
// interesting tokens), for the reader mutation tests.
#include <cstdint>
#include <string>

namespace cropsim::datasets::test {

class Mutator {
 public:
  explicit Mutator(uint64_t seed) : state_(seed * 0x9E3779B97F4A7C15ull + 1) {}
  std::string Mutate(const std::string& in);
  uint64_t Next();

 private:
  uint64_t state_;
};

}  // namespace cropsim::datasets::test
