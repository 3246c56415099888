#include "experiment/runner.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/random.h"
#include "core/version.h"

namespace cropsim::experiment {

namespace fs = std::filesystem;

Shard ParseShard(const std::string& text) {
  Shard s;
  const auto slash = text.find('/');
  auto bad = [&](const std::string& why) -> InputError {
    return InputError("--shard '" + text + "': " + why +
                      "; expected i/N with 0 <= i < N, e.g. 0/4");
  };
  if (slash == std::string::npos) throw bad("no '/'");
  try {
    size_t used_i = 0, used_n = 0;
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    if (a.empty() || b.empty() || a[0] == '-' || b[0] == '-')
      throw bad("not two non-negative integers");
    s.index = std::stoi(a, &used_i);
    s.count = std::stoi(b, &used_n);
    if (used_i != a.size() || used_n != b.size()) throw bad("not two integers");
  } catch (const std::logic_error&) {
    throw bad("not two integers");
  }
  if (s.count < 1) throw bad("N must be at least 1");
  if (s.index < 0 || s.index >= s.count) throw bad("i is outside [0, N)");
  return s;
}

nlohmann::json MakeHeader(const Experiment& e, const Shard& shard) {
  char host[256] = "unknown";
  gethostname(host, sizeof host - 1);
  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  nlohmann::json factors = nlohmann::json::array();
  for (const auto& f : e.factors) {
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& l : f.levels) levels.push_back(YamlToJson(l));
    factors.push_back(
        {{"path", f.path}, {"label", f.label}, {"paired", f.paired}, {"levels", levels}});
  }
  return {
      {"type", "header"},
      {"schema_version", kRecordSchemaVersion},
      {"context",
       {{"date", date},
        {"host_name", host},
        {"num_cpus", std::thread::hardware_concurrency()},
        {"program", "cropsim"},
        {"program_version", ProgramVersion()},
        {"git_revision", GitRevision()},
        {"build_type", BuildType()}}},
      {"experiment",
       {{"name", e.name},
        {"source", e.source},
        {"digest", e.digest},
        {"seed", e.seed},
        {"trials_per_cell", e.trials_per_cell},
        {"num_cells", e.num_cells()},
        {"num_trials", e.num_trials()},
        {"factors", factors}}},
      {"shard", {{"index", shard.index}, {"count", shard.count}}},
  };
}

RecordsFile ReadRecords(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the records file");
  RecordsFile r;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t pos = 0;
  bool first = true;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) {  // cut short: no newline yet
      ++r.bad_lines;
      break;
    }
    nlohmann::json j = nlohmann::json::parse(text.begin() + pos, text.begin() + nl, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("type")) {
      ++r.bad_lines;
      break;
    }
    if (first) {
      if (j["type"] != "header")
        throw InputError(path + ": the first line is not a records header");
      r.header = std::move(j);
      first = false;
    } else {
      if (j["type"] != "trial" || !j.contains("index") || !j.contains("record")) {
        ++r.bad_lines;
        break;
      }
      r.trials.push_back(std::move(j));
    }
    pos = nl + 1;
    r.valid_bytes = static_cast<long long>(pos);
  }
  return r;
}

namespace {

void WriteAll(int fd, const std::string& text, const std::string& path) {
  const char* p = text.data();
  size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
}

void WriteFileAtomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) throw std::runtime_error(tmp.string() + ": cannot write");
  }
  fs::rename(tmp, path);
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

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

// Checks that out_dir can take this run: refuses another experiment's or shard's results.
// `existing` is what out_dir's records file holds (null when there is none).
void CheckOutDir(const Experiment& e, const Shard& shard, const fs::path& dir,
                 const RecordsFile* existing) {
  const fs::path exp_file = dir / kExperimentFile;
  if (existing) {
    const RecordsFile& r = *existing;
    if (!r.header.is_null()) {
      const auto& he = r.header["experiment"];
      const std::string digest = he.value("digest", "");
      if (digest != e.digest) {
        const std::string name = he.value("name", "?");
        if (name == e.name)
          throw InputError(dir.string() + " holds results of experiment '" + name +
                           "' as it was when first run (digest " + digest +
                           "); the experiment has changed since (digest " + e.digest +
                           "). Use another --out, or restore the experiment file.");
        throw InputError(dir.string() + " holds results of another experiment ('" + name +
                         "', digest " + digest + "); use another --out for '" + e.name + "'");
      }
      const int si = r.header["shard"].value("index", 0), sn = r.header["shard"].value("count", 1);
      if (si != shard.index || sn != shard.count)
        throw InputError(dir.string() + " holds shard " + std::to_string(si) + "/" +
                         std::to_string(sn) + " of '" + e.name + "', not shard " +
                         std::to_string(shard.index) + "/" + std::to_string(shard.count) +
                         "; give each shard its own --out");
    }
  }
  if (fs::exists(exp_file) && HexDigest(ReadText(exp_file)) != e.digest)
    throw InputError(dir.string() + "/" + kExperimentFile +
                     " describes a different experiment than '" + e.source +
                     "'; use another --out");
}

}  // namespace

SweepSummary RunSweep(const Experiment& e, const SweepOptions& options,
                      const WorkerFactory& make_worker, const ScenarioValidator& validate) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.out_dir.empty()) throw InputError("sweep: --out is required");
  // Every cell's scenario is checked before anything is written: a bad factor path or level
  // fails now, not after an hour of trials.
  for (int c = 0; c < e.num_cells(); ++c) {
    const TrialSpec t = MakeTrial(e, c * e.trials_per_cell);
    try {
      validate(t.scenario, e.source);
    } catch (const InputError& ex) {
      throw InputError(e.source + ": cell " + std::to_string(c) + " " + t.factors.dump() + ": " +
                       ex.what());
    }
  }
  const fs::path dir(options.out_dir);
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw InputError(dir.string() + ": --out exists and is not a folder");
  fs::create_directories(dir);
  const fs::path rec_path = dir / kRecordsFile;
  std::optional<RecordsFile> existing;
  if (fs::exists(rec_path)) existing = ReadRecords(rec_path.string());
  CheckOutDir(e, options.shard, dir, existing ? &*existing : nullptr);

  SweepSummary summary;
  summary.records_file = rec_path.string();
  std::set<int> done;
  int harvested = 0;
  if (existing) {
    const RecordsFile& r = *existing;
    summary.truncated_lines = r.bad_lines;
    if (r.bad_lines > 0) fs::resize_file(rec_path, static_cast<uintmax_t>(r.valid_bytes));
    if (r.header.is_null()) {  // the header itself was cut short: start afresh
      fs::resize_file(rec_path, 0);
    }
    const std::string made_by = r.header.is_null()
                                    ? std::string(GitRevision())
                                    : r.header["context"].value("git_revision", "unknown");
    if (!r.trials.empty() && made_by != GitRevision())
      std::cerr << "warning: resuming " << r.trials.size() << " records made by cropsim " << made_by
                << "; this is " << GitRevision()
                << ". Use a fresh --out if the trial code changed in between.\n";
    for (const auto& t : r.trials) {
      const int k = t["index"].get<int>();
      if (k < 0 || k >= e.num_trials() || !options.shard.Contains(k)) continue;
      if (done.insert(k).second && t["record"].value("outcome", "") == "harvested") ++harvested;
    }
  }
  if (!fs::exists(dir / kExperimentFile))
    WriteFileAtomically(dir / kExperimentFile, e.canonical_text);

  const int fd = ::open(rec_path.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
  if (fd < 0)
    throw InputError(rec_path.string() + ": cannot open for appending: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (fs::file_size(rec_path) == 0) {
    WriteAll(fd, MakeHeader(e, options.shard).dump() + "\n", rec_path.string());
    ::fsync(fd);
  }

  std::vector<int> pending;
  for (int k = 0; k < e.num_trials(); ++k) {
    if (!options.shard.Contains(k)) continue;
    ++summary.shard_trials;
    if (!done.count(k)) pending.push_back(k);
  }
  summary.already_done = summary.shard_trials - static_cast<int>(pending.size());

  const int threads = std::max(
      1, std::min<int>(options.threads > 0 ? options.threads
                                           : static_cast<int>(std::thread::hardware_concurrency()),
                       std::max<size_t>(pending.size(), 1)));
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex write_mutex;
  int finished = 0;
  int done_total = summary.already_done;
  std::exception_ptr failure;

  std::mutex progress_mutex;
  std::condition_variable progress_cv;
  bool progress_done = false;
  const bool tty = isatty(STDERR_FILENO);
  auto print_progress = [&](bool final_line) {
    std::lock_guard<std::mutex> lock(write_mutex);
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rate = finished / std::max(elapsed, 1e-9);
    const double eta = rate > 0 ? (summary.shard_trials - done_total) / rate : NAN;
    const double success = done_total > 0 ? 100.0 * harvested / done_total : 0.0;
    char line[256];
    if (tty) {
      const int width = 30;
      const int filled = summary.shard_trials ? width * done_total / summary.shard_trials : width;
      std::string bar(filled, '=');
      if (filled < width) bar += '>' + std::string(width - filled - 1, ' ');
      std::snprintf(line, sizeof line, "\r[%s] %d/%d trials  %.1f/s  ETA %s  success %.1f%%   ",
                    bar.c_str(), done_total, summary.shard_trials, rate,
                    FormatDuration(eta).c_str(), success);
      std::cerr << line << (final_line ? "\n" : "") << std::flush;
    } else {
      std::snprintf(line, sizeof line, "sweep: %d/%d trials, %.2f trials/s, ETA %s, success %.1f%%",
                    done_total, summary.shard_trials, rate, FormatDuration(eta).c_str(), success);
      std::cerr << line << "\n" << std::flush;
    }
  };
  std::thread progress;
  if (options.progress) {
    progress = std::thread([&] {
      const auto period = tty ? std::chrono::milliseconds(200)
                              : std::chrono::milliseconds(static_cast<int>(
                                    1000 * std::max(0.1, options.progress_interval_s)));
      std::unique_lock<std::mutex> lock(progress_mutex);
      while (!progress_cv.wait_for(lock, period, [&] { return progress_done; })) {
        lock.unlock();
        print_progress(false);
        lock.lock();
      }
    });
  }

  auto work = [&] {
    try {
      std::unique_ptr<TrialWorker> worker = make_worker();
      while (!stop) {
        const size_t i = next.fetch_add(1);
        if (i >= pending.size()) break;
        const TrialSpec spec = MakeTrial(e, pending[i]);
        nlohmann::json record;
        try {
          record = worker->Run(spec);
        } catch (const std::exception& ex) {
          record = {{"outcome", "error"}, {"reason", std::string("trial threw: ") + ex.what()}};
        }
        const nlohmann::json line = {{"type", "trial"},
                                     {"index", spec.index},
                                     {"cell", spec.cell},
                                     {"repetition", spec.repetition},
                                     {"seed", spec.seed},
                                     {"factors", spec.factors},
                                     {"record", std::move(record)}};
        const std::string text = line.dump() + "\n";
        std::lock_guard<std::mutex> lock(write_mutex);
        WriteAll(fd, text, rec_path.string());
        ::fsync(fd);  // a record on disk survives a SIGKILL or power loss
        ++finished;
        ++done_total;
        if (line["record"].value("outcome", "") == "harvested") ++harvested;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(write_mutex);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  if (progress.joinable()) {
    {
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress_done = true;
    }
    progress_cv.notify_all();
    progress.join();
    print_progress(true);
  }
  if (failure) std::rethrow_exception(failure);
  summary.run = finished;
  summary.harvested = harvested;
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

int MergeShards(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw InputError("merge: give at least one shard folder");
  std::map<int, std::pair<nlohmann::json, std::string>> by_index;
  nlohmann::json first_header;
  std::string first_dir, experiment_text;
  for (const auto& d : dirs) {
    const fs::path rec = fs::path(d) / kRecordsFile;
    if (!fs::exists(rec))
      throw InputError(d + ": no " + kRecordsFile + " (not a sweep output folder)");
    RecordsFile r = ReadRecords(rec.string());
    if (r.header.is_null()) throw InputError(rec.string() + ": no header line");
    if (r.bad_lines > 0)
      throw InputError(rec.string() +
                       ": the last record is cut short; rerun that shard's sweep to "
                       "finish it before merging");
    if (first_header.is_null()) {
      first_header = r.header;
      first_dir = d;
      experiment_text = ReadText(fs::path(d) / kExperimentFile);
    } else if (r.header["experiment"]["digest"] != first_header["experiment"]["digest"]) {
      throw InputError(d + " holds experiment '" + r.header["experiment"].value("name", "?") +
                       "' (digest " + r.header["experiment"].value("digest", "?") + "), " +
                       first_dir + " holds '" + first_header["experiment"].value("name", "?") +
                       "' (digest " + first_header["experiment"].value("digest", "?") +
                       "): they cannot be merged");
    }
    for (auto& t : r.trials) {
      const int k = t["index"].get<int>();
      auto it = by_index.find(k);
      if (it != by_index.end())
        throw InputError("merge: trial " + std::to_string(k) + " is in both " + it->second.second +
                         " and " + d + " (overlapping shards)");
      by_index.emplace(k, std::make_pair(std::move(t), d));
    }
  }
  const int total = first_header["experiment"]["num_trials"].get<int>();
  std::vector<int> missing;
  for (int k = 0; k < total; ++k)
    if (!by_index.count(k)) missing.push_back(k);
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < std::min<size_t>(missing.size(), 10); ++i)
      list += (i ? ", " : "") + std::to_string(missing[i]);
    throw InputError("merge: " + std::to_string(missing.size()) + " of " + std::to_string(total) +
                     " trials are missing (gaps), e.g. " + list +
                     "; run or finish the missing shards first");
  }
  const fs::path out(out_dir);
  if (fs::exists(out / kRecordsFile))
    throw InputError(out_dir + " already holds " + kRecordsFile +
                     "; merge into an empty folder (nothing was overwritten)");
  fs::create_directories(out);
  nlohmann::json header = first_header;
  header["shard"] = {{"index", 0}, {"count", 1}};
  header["merged_from"] = dirs;
  std::string text = header.dump() + "\n";
  for (const auto& [k, t] : by_index) text += t.first.dump() + "\n";
  if (!fs::exists(out / kExperimentFile))
    WriteFileAtomically(out / kExperimentFile, experiment_text);
  WriteFileAtomically(out / kRecordsFile, text);
  return total;
}

TrialSpec TrialFromResults(const std::string& results_dir, int index, Experiment* experiment) {
  const fs::path file = fs::path(results_dir) / kExperimentFile;
  if (!fs::exists(file))
    throw InputError(results_dir + ": no " + kExperimentFile + " (not a sweep output folder)");
  Experiment e = LoadExperimentString(ReadText(file), file.string());
  if (index < 0 || index >= e.num_trials())
    throw InputError("--index " + std::to_string(index) + " is outside [0, " +
                     std::to_string(e.num_trials()) + ") for experiment '" + e.name + "' in " +
                     results_dir);
  TrialSpec t = MakeTrial(e, index);
  if (experiment) *experiment = std::move(e);
  return t;
}

}  // namespace cropsim::experiment
