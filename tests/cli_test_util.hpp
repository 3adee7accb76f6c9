#pragma once
// Shared by the command-line tests (tests/cli_*.cpp): run a shell command, keep its exit status and output.
#include <sys/wait.h>

#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace dem_cli_test {

struct Result {
  int status = -1;
  std::string out;  // stdout and stderr together
};

inline Result sh(const std::string& cmd) {
  Result r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) r.out += buf;
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  return r;
}

// `mpiexec -n RANKS --oversubscribe dem run ARGS`.
inline std::string dem_run(int ranks, const std::string& args) {
  return std::string(DEM_MPIEXEC) + " -n " + std::to_string(ranks) + " --oversubscribe " + DEM_EXE + " run " + args;
}

// A fresh, empty scratch directory for one test (named by the test and the process id).
inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() / ("dem_cli_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// The checkpoint files a run left in `dir`, oldest first (their names carry the zero-padded step).
inline std::vector<std::filesystem::path> checkpoints_in(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// The lines of `text` that start with `prefix` (digest lines of a run's output, say).
inline std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
  std::vector<std::string> out;
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    if (end - pos >= prefix.size() && text.compare(pos, prefix.size(), prefix) == 0) out.push_back(text.substr(pos, end - pos));
    pos = end + 1;
  }
  return out;
}

}  // namespace dem_cli_test
