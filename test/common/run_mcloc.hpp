// Runs the built mcloc as a user would: exit code and stdout. Every test of the command line
// (test/tools) goes through these, so they all run the same executable the same way (header only:
// test/common has no test executable of its own).
#pragma once

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <memory>
#include <string>

struct McLocRun {
  int exit_code;
  std::string out;
};

/// Path of the mcloc the build made.
inline std::string mcloc_path() { return std::string(MCL_BIN_DIR) + "/mcloc"; }

/// What happens to mcloc's stderr: dropped, or merged into McLocRun::out (to check error texts).
enum class McLocStderr { kDrop, kMerge };

/// Runs `mcloc <args>` through the shell and waits for it.
inline McLocRun run_mcloc(const std::string& args, McLocStderr err = McLocStderr::kDrop) {
  const std::string cmd = mcloc_path() + " " + args + (err == McLocStderr::kDrop ? " 2>/dev/null" : " 2>&1");
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) return {-1, "popen failed: " + cmd};
  std::string out;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0) out.append(buf.data(), n);
  const int status = pclose(pipe.release());
  return {WEXITSTATUS(status), out};
}

/// Starts `mcloc <args>` and returns its stdout while it runs (mcloc sim --serve); the caller reads
/// it and pcloses it (pclose's status is the exit status). nullptr when it cannot start.
inline FILE* start_mcloc(const std::string& args) { return popen((mcloc_path() + " " + args).c_str(), "r"); }
