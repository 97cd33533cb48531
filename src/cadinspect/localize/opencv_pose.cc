#include "cadinspect/localize/opencv_pose.h"

#include <opencv2/calib3d.hpp>

namespace cadinspect {

cv::Mat CameraMatrix(const Camera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
}

cv::Mat DistortionCoefficients(const Camera& camera) {
  const auto& d = camera.distortion();
  return (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
}

Rigid3 FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rotation(i, j) = r.at<double>(i, j);
  return Rigid3::FromNoisyRotation(rotation,
                                   Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

void ToRvecTvec(const Rigid3& pose, cv::Mat* rvec, cv::Mat* tvec) {
  cv::Mat r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.at<double>(i, j) = pose.rotation()(i, j);
  cv::Rodrigues(r, *rvec);
  *tvec = (cv::Mat_<double>(3, 1) << pose.translation().x(), pose.translation().y(), pose.translation().z());
}

}  // namespace cadinspect
