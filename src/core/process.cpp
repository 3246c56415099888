#include "core/process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "core/error.h"

extern char** environ;

namespace cropsim {

namespace fs = std::filesystem;

ProcessResult RunProcess(const std::vector<std::string>& argv) {
  ProcessResult r;
  CROPSIM_CHECK(!argv.empty(), "RunProcess needs a program");
  int pipe_fd[2];
  if (::pipe2(pipe_fd, O_CLOEXEC) != 0) {
    r.error = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fd[1]);
  if (rc != 0) {
    ::close(pipe_fd[0]);
    r.error = "cannot run " + argv[0] + ": " + std::strerror(rc);
    return r;
  }
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(pipe_fd[0], buf, sizeof buf);
    if (n > 0) {
      r.output.append(buf, static_cast<size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  ::close(pipe_fd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

std::string ExecutableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::string DataFile(const std::string& relative) {
  std::vector<fs::path> tried;
  if (const char* d = std::getenv("CROPSIM_DATA_DIR"); d && *d) tried.push_back(fs::path(d));
  const std::string exe_dir = ExecutableDir();
  if (!exe_dir.empty()) tried.push_back(fs::path(exe_dir) / ".." / "share" / "cropsim");
  tried.push_back(fs::path(CROPSIM_SOURCE_DIR) / "tools");
  std::string list;
  for (const auto& dir : tried) {
    const fs::path p = dir / relative;
    if (fs::is_regular_file(p)) return fs::weakly_canonical(p).string();
    list += (list.empty() ? "" : ", ") + p.string();
  }
  throw InputError("cannot find cropsim's " + relative + " (looked in " + list +
                   "); set CROPSIM_DATA_DIR to the folder that holds it");
}

}  // namespace cropsim
