#pragma once
// Seeded mutations of a valid input (byte flips, insertions, deletions, truncation, splices of
// interesting tokens), for the reader mutation tests; and the crash handler that keeps the
// input being read when the process dies.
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

/// On SIGSEGV, SIGBUS, SIGABRT, SIGFPE or SIGILL the input last passed to CurrentInput is
/// written to $TMPDIR/cropsim-mutation-crash-<name>.bin (tools/fuzz-readers names it) before
/// the process dies of the signal.
void SaveInputOnCrash(const std::string& name);
/// The input being read now (nullptr: none); it must live until the next call.
void CurrentInput(const std::string* input);

/// The number of mutated inputs per seed: $CROPSIM_MUTATIONS, else `fallback`.
long MutationCount(long fallback);

}  // namespace cropsim::datasets::test
