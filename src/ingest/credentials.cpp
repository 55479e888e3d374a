#include "multicam_localization/ingest/credentials.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace mcl::ingest {

Credentials read_credentials_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw std::runtime_error("credentials_file '" + path + "' cannot be read (missing?)");
  if (!S_ISREG(st.st_mode)) throw std::runtime_error("credentials_file '" + path + "' is not a regular file");
  if (st.st_mode & (S_IRWXG | S_IRWXO)) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw std::runtime_error("credentials_file '" + path + "' has mode " + mode +
                             ": others can read it; run chmod 600 '" + path + "'");
  }
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line))
    throw std::runtime_error("credentials_file '" + path + "' is empty: write user:password in it");
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n' || line.back() == ' ')) line.pop_back();
  const size_t colon = line.find(':');
  if (colon == std::string::npos || colon == 0) {
    throw std::runtime_error("credentials_file '" + path + "' must hold one line user:password");
  }
  return {line.substr(0, colon), line.substr(colon + 1)};
}

}  // namespace mcl::ingest
