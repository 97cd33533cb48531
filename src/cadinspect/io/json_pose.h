// Rigid transforms in JSON: 16 numbers, row-major [R t; 0 0 0 1] (FORMATS.md); vectors as
// three numbers.
#pragma once

#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

// InputError naming the file and key for a wrong count, non-finite numbers, a rotation
// that is not orthonormal within 1e-4, a reflection or a last row other than 0 0 0 1.
Rigid3 ParsePose(const JsonNode& node);
Json PoseToJson(const Rigid3& pose);
// A 3-vector as [x, y, z].
Json VectorToJson(const Eigen::Vector3d& v);

}  // namespace cadinspect
