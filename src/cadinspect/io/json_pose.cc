#include "cadinspect/io/json_pose.h"

namespace cadinspect {

Rigid3 ParsePose(const JsonNode& node) {
  const std::vector<double> values = node.AsDoubles(16);
  const RowMajorCheck check = CheckRowMajor(values.data());
  if (!check.ok) node.Fail(check.problem);
  return Rigid3FromRowMajor(values.data());
}

Json PoseToJson(const Rigid3& pose) {
  Json array = Json::array();
  for (double v : pose.ToRowMajor()) array.push_back(v);
  return array;
}

Json VectorToJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

}  // namespace cadinspect
