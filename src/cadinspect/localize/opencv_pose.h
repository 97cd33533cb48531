// Poses and cameras as OpenCV's calib3d functions take them (solvePnP and friends): a
// rotation vector and a translation, the 3x3 camera matrix and the five distortion
// coefficients k1 k2 p1 p2 k3.
#pragma once

#include <opencv2/core.hpp>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

cv::Mat CameraMatrix(const Camera& camera);            // CV_64F 3x3
cv::Mat DistortionCoefficients(const Camera& camera);  // CV_64F 1x5
// The rotation is re-orthonormalised (Rigid3::FromNoisyRotation).
Rigid3 FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec);
void ToRvecTvec(const Rigid3& pose, cv::Mat* rvec, cv::Mat* tvec);

}  // namespace cadinspect
