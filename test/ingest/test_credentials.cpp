// read_credentials_file: user:password from a file only its owner can read.
#include "multicam_localization/ingest/credentials.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <fstream>

using mcl::ingest::read_credentials_file;

namespace {

std::string write_file(const std::string& name, const std::string& content, mode_t mode) {
  const std::string path = std::string(::testing::TempDir()) + "/mcl_cred_" + name + "_" + std::to_string(::getpid());
  std::ofstream(path) << content;
  ::chmod(path.c_str(), mode);
  return path;
}

std::string error_of(const std::string& path) {
  try {
    read_credentials_file(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Credentials, ReadsUserAndPasswordFromAnOwnerOnlyFile) {
  const std::string path = write_file("ok", "admin:pa:ss word\n", 0600);
  const auto c = read_credentials_file(path);
  EXPECT_EQ(c.username, "admin");
  EXPECT_EQ(c.password, "pa:ss word");  // everything after the first ':'
  ::chmod(path.c_str(), 0400);
  EXPECT_EQ(read_credentials_file(path).username, "admin");
  std::remove(path.c_str());
}

TEST(Credentials, RefusesAFileOthersCanReadWithoutPrintingThePassword) {
  for (mode_t mode : {0644, 0640, 0604, 0660}) {
    const std::string path = write_file("open", "admin:hunter2\n", mode);
    const std::string error = error_of(path);
    EXPECT_NE(error.find("chmod 600"), std::string::npos) << error;
    EXPECT_EQ(error.find("hunter2"), std::string::npos) << error;
    std::remove(path.c_str());
  }
}

TEST(Credentials, MalformedOrMissingFilesAreClearErrors) {
  EXPECT_NE(error_of("/nonexistent/credentials").find("cannot be read"), std::string::npos);
  const std::string empty = write_file("empty", "", 0600);
  EXPECT_NE(error_of(empty).find("empty"), std::string::npos);
  const std::string no_colon = write_file("nocolon", "hunter2\n", 0600);
  const std::string error = error_of(no_colon);
  EXPECT_NE(error.find("user:password"), std::string::npos) << error;
  EXPECT_EQ(error.find("hunter2"), std::string::npos) << error;
  std::remove(empty.c_str());
  std::remove(no_colon.c_str());
}
