// Camera credentials from a file instead of a ROS parameter (parameters are readable by anyone on
// the ROS master: rosparam get, roslaunch --dump-params, /proc/PID/cmdline for _password:=).
#pragma once

#include <string>

namespace mcl::ingest {

struct Credentials {
  std::string username;
  std::string password;
};

// Reads "user:password" (the first line; the password may contain ':'). The file must be a regular
// file readable by its owner only (mode 0600 or 0400): a file others can read is refused, like ssh
// refuses a private key. Throws std::runtime_error saying what is wrong and how to fix it; the
// message never contains the password.
Credentials read_credentials_file(const std::string& path);

}  // namespace mcl::ingest
