#include "mutation.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace cropsim::datasets::test {

namespace {
// For the crash handler (async-signal-safe: open, write and close only).
const std::string* g_current = nullptr;
char g_crash_file[512];

void OnCrash(int sig) {
  if (g_current) {
    const int fd = ::open(g_crash_file, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      [[maybe_unused]] ssize_t n = ::write(fd, g_current->data(), g_current->size());
      ::close(fd);
    }
  }
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}
}  // namespace

void SaveInputOnCrash(const std::string& name) {
  std::snprintf(g_crash_file, sizeof g_crash_file, "%s/cropsim-mutation-crash-%s.bin",
                std::filesystem::temp_directory_path().c_str(), name.c_str());
  for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) ::signal(sig, OnCrash);
}

void CurrentInput(const std::string* input) { g_current = input; }

long MutationCount(long fallback) {
  const char* env = std::getenv("CROPSIM_MUTATIONS");
  return env ? std::atol(env) : fallback;
}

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
