// mcloc detect-* as a user runs them: the real executable on real images, one JSON line per image.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sstream>
#include <string>
#include <vector>

#include "../common/run_mcloc.hpp"

namespace {

struct Result {
  int exit_code;
  std::vector<nlohmann::json> lines;
};

Result mcloc(const std::string& args) {
  const McLocRun run = run_mcloc(args);
  Result r{run.exit_code, {}};
  std::stringstream ss(run.out);
  std::string line;
  while (std::getline(ss, line))
    if (auto j = nlohmann::json::parse(line, nullptr, false); j.is_object())
      r.lines.push_back(j);  // error text is pretty-printed
  return r;
}

const std::string kData = MCL_OPENCV_DATA_DIR;

}  // namespace

TEST(McLocDetect, CheckerboardOneObjectPerImageAndUnreadableImagesReported) {
  const auto r = mcloc("detect-checkerboard --json " + kData + "/left01.jpg " + kData + "/aloeL.jpg /no/such.jpg");
  EXPECT_EQ(r.exit_code, 1);  // the unreadable image
  ASSERT_EQ(r.lines.size(), 3u);
  EXPECT_EQ(r.lines[0].at("observations").size(), 54u);
  EXPECT_EQ(r.lines[0].at("board_cols"), 9);
  EXPECT_GT(r.lines[0].at("time_ms").get<double>(), 0.0);
  EXPECT_TRUE(r.lines[1].at("observations").empty());
  EXPECT_FALSE(r.lines[2].at("ok").get<bool>());
  EXPECT_NE(r.lines[2].at("error").get<std::string>().find("/no/such.jpg"), std::string::npos);
}

TEST(McLocDetect, TagsWithPosesAndBlobs) {
  const std::string visp = std::string(MCL_VISP_DATA_DIR) + "/ViSP-images/AprilTag/AprilTag.pgm";
  auto r = mcloc("detect-tags --json --decimate 1 " + visp);
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_EQ(r.lines[0].at("observations").size(), 12u);
  EXPECT_EQ(r.lines[0].at("observations")[0].at("corners_px").size(), 4u);
  EXPECT_EQ(mcloc("detect-tags --json --tag-size 0.05 " + visp).exit_code, 2);  // no --camera
  EXPECT_EQ(mcloc("detect-tags --json --family nope " + visp).exit_code, 1);
  r = mcloc("detect-blobs --json --classes " + std::string(MCL_SOURCE_DIR) + "/config/blob_classes.yaml " + kData +
            "/left01.jpg");
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.lines[0].at("detector"), "blob");
  EXPECT_EQ(mcloc("detect-blobs --json " + kData + "/left01.jpg").exit_code, 2);  // --classes missing
}
