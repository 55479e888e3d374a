#include "multicam_localization/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace mcl::io {
namespace {

std::runtime_error errno_error(const std::string& what, const std::string& path) {
  return std::runtime_error(what + " '" + path + "': " + std::strerror(errno));
}

void fsync_path(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) throw errno_error("cannot open for fsync", path);
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw errno_error("fsync failed on", path);
}

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

}  // namespace

void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& writer) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw errno_error("cannot create temporary file", tmp);
    try {
      writer(out);
    } catch (...) {
      out.close();
      std::remove(tmp.c_str());
      throw;
    }
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw errno_error("cannot write temporary file", tmp);
    }
  }
  try {
    fsync_path(tmp, O_RDONLY);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }

  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    // Keep the previous version. A hard link leaves `path` in place until the final rename.
    const std::string bak = path + ".bak";
    const std::string bak_tmp = bak + ".tmp." + std::to_string(::getpid());
    ::unlink(bak_tmp.c_str());
    if (::link(path.c_str(), bak_tmp.c_str()) != 0 || ::rename(bak_tmp.c_str(), bak.c_str()) != 0) {
      const auto err = errno_error("cannot keep backup", bak);
      ::unlink(bak_tmp.c_str());
      std::remove(tmp.c_str());
      throw err;
    }
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const auto err = errno_error("cannot rename temporary file over", path);
    std::remove(tmp.c_str());
    throw err;
  }
  fsync_path(directory_of(path), O_RDONLY | O_DIRECTORY);
}

void write_file_atomically(const std::string& path, const std::string& content) {
  write_file_atomically(
      path, [&content](std::ostream& out) { out.write(content.data(), static_cast<std::streamsize>(content.size())); });
}

}  // namespace mcl::io
