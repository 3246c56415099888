#pragma once
/// Private to the experiment module: the sweep's progress line on stderr (a bar on a terminal,
/// a plain line every interval otherwise), drawn from its own thread.
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace cropsim::experiment {

struct ProgressCounts {
  int done = 0;       // trials of the shard on disk
  int total = 0;      // trials in the shard
  int run_now = 0;    // finished by this run (for the rate)
  int harvested = 0;  // over `done`
};

class SweepProgress {
 public:
  /// `counts` is called under the caller's lock (`mutex`) to read the figures.
  SweepProgress(bool enabled, double interval_s, std::mutex* mutex,
                std::function<ProgressCounts()> counts);
  ~SweepProgress();  // stops the thread and prints the final line
  void Stop();

 private:
  void Print(bool final_line);

  bool enabled_;
  bool tty_;
  std::mutex* mutex_;
  std::function<ProgressCounts()> counts_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  std::mutex wait_mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace cropsim::experiment
