#include "experiment/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>

namespace cropsim::experiment {

namespace {

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  const int t = static_cast<int>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%dh%02dm", t / 3600, (t / 60) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dm%02ds", t / 60, t % 60);
  return buf;
}

}  // namespace

SweepProgress::SweepProgress(bool enabled, double interval_s, std::mutex* mutex,
                             std::function<ProgressCounts()> counts)
    : enabled_(enabled), tty_(isatty(STDERR_FILENO)), mutex_(mutex), counts_(std::move(counts)) {
  if (!enabled_) return;
  const auto period =
      tty_ ? std::chrono::milliseconds(200)
           : std::chrono::milliseconds(static_cast<int>(1000 * std::max(0.1, interval_s)));
  thread_ = std::thread([this, period] {
    std::unique_lock<std::mutex> lock(wait_mutex_);
    while (!cv_.wait_for(lock, period, [&] { return stop_; })) {
      lock.unlock();
      Print(false);
      lock.lock();
    }
  });
}

SweepProgress::~SweepProgress() { Stop(); }

void SweepProgress::Stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(wait_mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  Print(true);
}

void SweepProgress::Print(bool final_line) {
  std::lock_guard<std::mutex> lock(*mutex_);
  const ProgressCounts c = counts_();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  const double rate = c.run_now / std::max(elapsed, 1e-9);
  const double eta = rate > 0 ? (c.total - c.done) / rate : NAN;
  const double success = c.done > 0 ? 100.0 * c.harvested / c.done : 0.0;
  char line[256];
  if (tty_) {
    const int width = 30;
    const int filled = c.total ? width * c.done / c.total : width;
    std::string bar(filled, '=');
    if (filled < width) bar += '>' + std::string(width - filled - 1, ' ');
    std::snprintf(line, sizeof line, "\r[%s] %d/%d trials  %.1f/s  ETA %s  success %.1f%%   ",
                  bar.c_str(), c.done, c.total, rate, FormatDuration(eta).c_str(), success);
    std::cerr << line << (final_line ? "\n" : "") << std::flush;
  } else {
    std::snprintf(line, sizeof line, "sweep: %d/%d trials, %.2f trials/s, ETA %s, success %.1f%%",
                  c.done, c.total, rate, FormatDuration(eta).c_str(), success);
    std::cerr << line << "\n" << std::flush;
  }
}

}  // namespace cropsim::experiment
