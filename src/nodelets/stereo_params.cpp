#include "stereo_params.hpp"

namespace mcl::nodelets {

stereo::MatcherParams matcher_params_from_config(multicam_localization::StereoAvoidanceConfig& c) {
  stereo::MatcherParams p;
  p.method = static_cast<stereo::MatchMethod>(c.method);
  p.scale = c.scale == 0   ? stereo::MatchScale::kFull
            : c.scale == 1 ? stereo::MatchScale::kHalfRight
                           : stereo::MatchScale::kHalf;
  p.min_disparity = c.min_disparity;
  p.num_disparities = c.num_disparities;
  p.block_size = c.block_size;
  p.prefilter_cap = c.prefilter_cap;
  p.p1 = c.p1;
  p.p2 = c.p2;
  p.uniqueness_ratio = c.uniqueness_ratio;
  p.speckle_window_size = c.speckle_window_size;
  p.speckle_range = c.speckle_range;
  p.disp12_max_diff = c.disp12_max_diff;
  p.bm_texture_threshold = c.bm_texture_threshold;
  p.wls = c.wls;
  p.wls_lambda = c.wls_lambda;
  p.wls_sigma = c.wls_sigma;
  p.wls_lrc_threshold = c.wls_lrc_threshold;
  p.parallel_views = c.parallel_views;
  p = stereo::snapped(p);
  c.num_disparities = p.num_disparities;
  c.block_size = p.block_size;
  return p;
}

stereo::AvoidanceParams avoidance_params_from_config(const multicam_localization::StereoAvoidanceConfig& c) {
  stereo::AvoidanceParams a;
  a.threat_distance_m = c.threat_distance_m;
  a.occupancy_threshold = c.occupancy_threshold;
  a.min_valid_fraction = c.min_valid_fraction;
  a.switch_margin = c.switch_margin;
  a.min_obstacle_height_m = c.min_obstacle_height_m;
  return a;
}

}  // namespace mcl::nodelets
