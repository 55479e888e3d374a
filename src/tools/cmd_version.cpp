#include "command.hpp"

#include <opencv2/core/version.hpp>

#include <Eigen/Core>

namespace {

int run_version(const mcl::tools::ParsedArgs& args) {
  mcl::tools::emit(args, {{"name", "multicam_localization"},
                          {"version", MCL_VERSION},
                          {"opencv", CV_VERSION},
                          {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
                                        "." + std::to_string(EIGEN_MINOR_VERSION)}});
  return 0;
}

MCLOC_COMMAND(
    {"version", "print the version of mcloc and of the libraries it was built with", "[--json]", {}, run_version});

}  // namespace
