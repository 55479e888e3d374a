// check_calibration_to_save: the requests a careless set_camera_info caller sends (NaN or inf in K,
// fx <= 0, 100 distortion values, model "rubbish", a 0x0 size, a principal point off the image)
// are each refused with the field named; a real calibration passes.
#include "multicam_localization/camera/camera_info.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

using mcl::camera::CameraCalibration;
using mcl::camera::check_calibration_to_save;

namespace {

CameraCalibration good() {
  CameraCalibration c;
  c.camera_name = "cam1";
  c.width = 1280;
  c.height = 720;
  c.K << 1000, 0, 640, 0, 1001, 360, 0, 0, 1;
  c.distortion_model = "plumb_bob";
  c.D = {-0.1, 0.05, 0.001, -0.002, 0.0};
  c.set_monocular_projection();
  return c;
}

}  // namespace

TEST(CalibrationToSave, ARealCalibrationPasses) {
  EXPECT_EQ(check_calibration_to_save(good()), "");
  CameraCalibration rational = good();
  rational.distortion_model = "rational_polynomial";
  rational.D.assign(8, 0.01);
  EXPECT_EQ(check_calibration_to_save(rational), "");
  // A principal point a little outside a cropped image is within the margin.
  CameraCalibration cropped = good();
  cropped.K(0, 2) = -50;
  cropped.set_monocular_projection();
  EXPECT_EQ(check_calibration_to_save(cropped), "");
}

TEST(CalibrationToSave, EachBadFieldIsRefusedByName) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  struct Case {
    std::string what;
    std::function<void(CameraCalibration&)> spoil;
    std::string named;  // must appear in the message
  };
  const std::vector<Case> cases = {
      {"NaN fx", [&](CameraCalibration& c) { c.K(0, 0) = nan; }, "fx is not finite"},
      {"inf cy", [&](CameraCalibration& c) { c.K(1, 2) = inf; }, "cy is not finite"},
      {"fx = 0", [](CameraCalibration& c) { c.K(0, 0) = 0; }, "fx = 0"},
      {"fy < 0", [](CameraCalibration& c) { c.K(1, 1) = -5; }, "fy = -5"},
      {"K[2][2] = 2", [](CameraCalibration& c) { c.K(2, 2) = 2; }, "camera_matrix must be"},
      {"100 coefficients", [](CameraCalibration& c) { c.D.assign(100, 0.0); }, "takes 5, got 100"},
      {"4 coefficients", [](CameraCalibration& c) { c.D.assign(4, 0.0); }, "takes 5, got 4"},
      {"model rubbish", [](CameraCalibration& c) { c.distortion_model = "rubbish"; }, "distortion_model 'rubbish'"},
      {"model empty", [](CameraCalibration& c) { c.distortion_model = ""; }, "distortion_model ''"},
      {"NaN k2", [&](CameraCalibration& c) { c.D[1] = nan; }, "distortion_coefficients[1]"},
      {"0x0", [](CameraCalibration& c) { c.width = c.height = 0; }, "image_width = 0"},
      {"height 0", [](CameraCalibration& c) { c.height = 0; }, "image_height = 0"},
      {"cx off the image", [](CameraCalibration& c) { c.K(0, 2) = 5000; }, "cx = 5000"},
      {"cy negative", [](CameraCalibration& c) { c.K(1, 2) = -400; }, "cy = -400"},
      {"R not a rotation", [](CameraCalibration& c) { c.R(0, 0) = 2; }, "rectification_matrix"},
      {"P zero", [](CameraCalibration& c) { c.P.setZero(); }, "projection_matrix"},
      {"P NaN", [&](CameraCalibration& c) { c.P(0, 3) = nan; }, "projection_matrix is not finite"},
  };
  for (const Case& k : cases) {
    CameraCalibration c = good();
    k.spoil(c);
    const std::string message = check_calibration_to_save(c);
    EXPECT_NE(message.find(k.named), std::string::npos) << k.what << ": got '" << message << "'";
  }
}
