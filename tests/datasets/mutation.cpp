#include "mutation.h"

namespace cropsim::datasets::test {

uint64_t Mutator::Next() {  // splitmix64
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::string Mutator::Mutate(const std::string& in) {
  static const char* kTokens[] = {"-1",
                                  "1e308",
                                  "nan",
                                  "0",
                                  "99999999999",
                                  "\"",
                                  "[",
                                  "]",
                                  "{",
                                  "}",
                                  ",",
                                  ":",
                                  "null",
                                  "true",
                                  "\n",
                                  " ",
                                  "element vertex ",
                                  "property float x\n",
                                  "end_header\n",
                                  "list",
                                  "binary_big_endian",
                                  "4294967295",
                                  "-0.0",
                                  "1e-320",
                                  "DATA binary\n",
                                  "DATA binary_compressed\n",
                                  "FIELDS x y z\n",
                                  "SIZE 8 8 8 1\n",
                                  "TYPE I U F\n",
                                  "COUNT 3\n",
                                  "WIDTH 100000\n",
                                  "op=\x02",
                                  "op=\x05",
                                  "compression=lz4",
                                  "compression=bz2",
                                  "size=",
                                  "\xff\xff\xff\x7f",
                                  "\x01\x01\x01\x01"};
  std::string s = in;
  const int edits = 1 + static_cast<int>(Next() % 4);
  for (int e = 0; e < edits; ++e) {
    const size_t n = s.size();
    const size_t at = n ? Next() % n : 0;
    switch (Next() % 6) {
      case 0:
        if (n) s[at] = static_cast<char>(Next());
        break;
      case 1:
        if (n) s[at] ^= static_cast<char>(1u << (Next() % 8));
        break;
      case 2:
        s.insert(at, kTokens[Next() % (sizeof kTokens / sizeof *kTokens)]);
        break;
      case 3:
        if (n) s.erase(at, 1 + Next() % 16);
        break;
      case 4:
        s.resize(at);
        break;
      case 5:
        if (n > 1) {
          const size_t from = Next() % n, len = 1 + Next() % 32;
          s.insert(at, s.substr(from, len));
        }
        break;
    }
  }
  return s;
}

}  // namespace cropsim::datasets::test
