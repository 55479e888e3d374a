// Runs the built mcloc as a user would: exit code and stdout (stderr dropped). Shared by the test
// folders (header only: test/common has no test executable of its own).
#pragma once

#include <array>
#include <cstdio>
#include <memory>
#include <string>
#include <sys/wait.h>

struct McLocRun {
  int exit_code;
  std::string out;
};

inline McLocRun run_mcloc(const std::string& args) {
  const std::string cmd = std::string(MCL_BIN_DIR) + "/mcloc " + args + " 2>/dev/null";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  std::string out;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0) out.append(buf.data(), n);
  const int status = pclose(pipe.release());
  return {WEXITSTATUS(status), out};
}
