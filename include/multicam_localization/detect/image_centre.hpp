// Where the centroid of a round target's image lies. Through a pinhole, a sphere or a circle images
// as an ellipse (a conic) whose centre - what a moments centroid measures - is not the projection
// of the target's centre: the sphere's ellipse is pushed away from the principal point by about
// f tan(theta) (r / d)^2 / cos^2(theta) (theta: off-axis angle, r / d: radius over distance), the
// tilted circle's towards its far side. These give the exact ellipse centre so a consumer (the
// triangulator) can compare or correct; see README "detect" for the sizes in the lab.
#pragma once

#include <Eigen/Core>

namespace mcl::detect {

// Centre of the image ellipse of a sphere (centre in the camera's optical frame, radius in m)
// through the ideal pinhole K (no distortion). Throws std::invalid_argument when the camera is
// inside the sphere or the sphere is not entirely in front of the camera (the image is no ellipse).
Eigen::Vector2d sphere_image_centre(const Eigen::Matrix3d& K, const Eigen::Vector3d& centre_cam, double radius_m);

// Centre of the image ellipse of a circle (centre, unit normal of its plane, both in the camera
// frame; radius in m). Throws std::invalid_argument when the circle is seen edge-on or crosses
// the plane z = 0.
Eigen::Vector2d circle_image_centre(const Eigen::Matrix3d& K, const Eigen::Vector3d& centre_cam,
                                    const Eigen::Vector3d& normal_cam, double radius_m);

}  // namespace mcl::detect
