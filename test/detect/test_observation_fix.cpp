// From detector output to fixes: the target's blobs chosen among distractors, the approximate-time
// synchronizer's grouping, timeouts, stale messages and motion compensation.
#include "../common/lab_rig.hpp"
#include "multicam_localization/detect/observation_fix.hpp"
#include "multicam_localization/detect/observation_synchronizer.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace mcl::detect;
using mcl::geometry::views_of;
using mcl::test::lab_rig;
using mcl::test::observe;

TEST(ObservationFix, FixFromObservationSetsWithADistractorBlob) {
  const auto rig = lab_rig(4);
  const auto views = views_of(rig);
  const Eigen::Vector3d X(3.3, 2.2, 0.3);
  std::vector<std::optional<mcl::detect::ObservationSet>> sets(4);
  for (int i = 0; i < 4; ++i) sets[i] = observe(rig[i], X, 1.0);
  // Camera 2 also sees an orange cone elsewhere and a green blob at the target's pixel.
  auto cone = observe(rig[2], {1.5, 3.5, 0.2}, 1.0).observations[0];
  sets[2]->observations.insert(sets[2]->observations.begin(), cone);
  auto green = sets[2]->observations[1];
  green.class_name = "green";
  green.pixel += Eigen::Vector2d(40, 0);
  sets[2]->observations.push_back(green);
  TargetSelector orange;
  orange.class_name = "orange";
  const auto r = fix_from_observation_sets(views, sets, orange, {});
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.used_cameras.size(), 4u);
  EXPECT_LT((r.position_map - X).norm(), 1e-8);
  sets[1].reset();
  sets[3].reset();
  sets[2].reset();
  const auto one = fix_from_observation_sets(views, sets, orange, {});
  EXPECT_FALSE(one.ok);
  EXPECT_NE(one.error.find("at least 2"), std::string::npos) << one.error;
}

TEST(ObservationSynchronizer, GroupsByStampReleasesOnTimeoutAndCountsStale) {
  const auto rig = lab_rig(3);
  ObservationSynchronizer sync(3, 0.03, 0.2);
  ObservationSynchronizer::Compensation grouping_only;  // the grouping alone (compensation: below)
  grouping_only.enabled = false;
  sync.set_compensation(grouping_only);
  const Eigen::Vector3d X(3, 2.5, 0.3);
  // Frame at t=1.0 from all three (jittered by up to 12 ms): released as soon as complete.
  EXPECT_TRUE(sync.push(0, observe(rig[0], X, 1.000)));
  EXPECT_TRUE(sync.push(1, observe(rig[1], X, 1.012)));
  EXPECT_TRUE(sync.pop_ready().empty());
  EXPECT_TRUE(sync.push(2, observe(rig[2], X, 0.995)));
  auto groups = sync.pop_ready();
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_DOUBLE_EQ(groups[0].stamp_s, 0.995);
  EXPECT_EQ(groups[0].missing, 0);
  // Frame at t=1.1: camera 2 silent; released only once a message > 1.1 + 0.2 arrives.
  sync.push(0, observe(rig[0], X, 1.100));
  sync.push(1, observe(rig[1], X, 1.101));
  sync.push(0, observe(rig[0], X, 1.200));
  EXPECT_TRUE(sync.pop_ready().empty());
  sync.push(0, observe(rig[0], X, 1.310));
  groups = sync.pop_ready();
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_EQ(groups[0].missing, 1);
  EXPECT_FALSE(groups[0].sets[2].has_value());
  EXPECT_DOUBLE_EQ(groups[0].sets[1]->stamp_s, 1.101);
  // Camera 2's frame for t=1.1 arrives late: stale, counted, no effect.
  EXPECT_FALSE(sync.push(2, observe(rig[2], X, 1.098)));
  EXPECT_EQ(sync.stale_count(), 1);
  EXPECT_FALSE(sync.push(7, observe(rig[2], X, 2.0)));  // no such camera
  const auto rest = sync.flush();
  ASSERT_EQ(rest.size(), 2u);  // 1.2 and 1.31, camera 0 only
  EXPECT_EQ(sync.missing_count(), 1 + 2 + 2);
}

TEST(ObservationSynchronizer, MovesLaterMembersToTheGroupsInstant) {
  // A marker moving at 0.5 m/s; camera 0 exposes at 0.0, 0.1, ...; camera 1 20 ms later and stamps
  // on its own clock 30 ms ahead (offset +0.03); camera 2 40 ms later. Compensated, every member
  // of a group must be where the marker was at the group's instant, and the fix on the truth there.
  const auto rig = lab_rig(3);
  const auto marker = [](double t) { return Eigen::Vector3d(2.0 + 0.5 * t, 2.5, 0.3); };
  ObservationSynchronizer sync(3, 0.05, 0.2);
  sync.set_time_offset(1, 0.03);
  const double lag[3] = {0.0, 0.02, 0.04}, stamp_offset[3] = {0.0, 0.03, 0.0};
  std::vector<ObservationSynchronizer::Group> groups;
  for (int k = 0; k < 6; ++k)
    for (int c = 0; c < 3; ++c) {
      const double exposure = 0.1 * k + lag[c];
      auto set = observe(rig[c], marker(exposure), exposure);
      set.stamp_s = exposure + stamp_offset[c];
      ASSERT_TRUE(sync.push(c, set));
      for (auto& g : sync.pop_ready()) groups.push_back(std::move(g));
    }
  ASSERT_EQ(groups.size(), 6u);
  // The first group: cameras 1 and 2 have no earlier frame to interpolate from: left out, counted.
  EXPECT_EQ(groups[0].uncompensated, 2);
  EXPECT_FALSE(groups[0].sets[1].has_value());
  for (size_t g = 1; g < groups.size(); ++g) {
    const double t = 0.1 * static_cast<double>(g);
    EXPECT_NEAR(groups[g].stamp_s, t, 1e-9);
    EXPECT_EQ(groups[g].uncompensated, 0);
    EXPECT_NEAR(groups[g].member_stamps_s[2], t + 0.04, 1e-9);  // the member's own exposure
    std::vector<std::optional<mcl::detect::ObservationSet>> sets = groups[g].sets;
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(sets[c].has_value()) << "group " << g << " camera " << c;
      EXPECT_NEAR(sets[c]->stamp_s, t, 1e-9);
      const auto truth_px = observe(rig[c], marker(t), t).observations[0].pixel;
      EXPECT_LT((sets[c]->observations[0].pixel - truth_px).norm(), 0.02) << "group " << g << " camera " << c;
    }
    const auto fix = fix_from_observation_sets(views_of(rig), sets, TargetSelector{"orange", {}}, {});
    ASSERT_TRUE(fix.ok) << fix.error;
    EXPECT_LT((fix.position_map - marker(t)).norm(), 2e-4);
  }
  EXPECT_EQ(sync.uncompensated_count(), 2);

  // Without compensation the same frames give a fix where no camera saw the marker.
  ObservationSynchronizer raw(3, 0.05, 0.2);
  ObservationSynchronizer::Compensation off;
  off.enabled = false;
  raw.set_compensation(off);
  raw.set_time_offset(1, 0.03);
  for (int c = 0; c < 3; ++c) {
    const double exposure = 0.5 + lag[c];
    auto set = observe(rig[c], marker(exposure), exposure);
    set.stamp_s = exposure + stamp_offset[c];
    raw.push(c, set);
  }
  const auto plain = raw.flush();
  ASSERT_EQ(plain.size(), 1u);
  const auto off_fix = fix_from_observation_sets(views_of(rig), plain[0].sets, TargetSelector{"orange", {}}, {});
  ASSERT_TRUE(off_fix.ok);
  EXPECT_GT((off_fix.position_map - marker(0.5)).norm(), 0.005);
  EXPECT_THROW(sync.set_time_offset(0, NAN), std::invalid_argument);
}
