// One camera's extrinsics from its image, shared by the extrinsic_calibrator node and mcloc:
// detect the reference points (colour blobs, numbered by PnP consistency), or the floor board
// (numbered from reference points 1, 2, 3 seen as blobs), then PnP.
#pragma once

#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/calib/extrinsic.hpp"
#include "multicam_localization/detect/blob_detector.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mcl::calib {

struct ExtrinsicInputs {
  ReferencePoints reference;            // numbered points (and the optional floor board)
  detect::BlobDetectorParams blobs;     // how the reference points look (one colour class)
  double max_numbering_rms_px = 3.0;    // best blob numbering must reproject below this
  PnpOptions pnp;
};

// Default blob parameters for orange reference points (OpenCV HSV 5..22, S >= 120, V >= 90,
// circularity >= 0.3 since floor discs are seen as ellipses).
detect::BlobDetectorParams default_reference_blob_params();

struct CameraSolution {
  PnpResult pose;
  std::vector<Eigen::Vector3d> points_map;  // the correspondences used
  std::vector<Eigen::Vector2d> pixels;
  std::string method;                       // "points" or "board"
  int blobs_detected = 0;
};

// method "points" or "board". Throws std::invalid_argument / std::runtime_error with what to do
// (no blobs, too few, ambiguous numbering, board not found, wrong board size, RMS too high).
CameraSolution solve_camera_from_image(const std::string& method, const cv::Mat& bgr,
                                       const camera::CameraCalibration& calib, const ExtrinsicInputs& inputs);

}  // namespace mcl::calib
