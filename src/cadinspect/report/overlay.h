// Drawings of an inspection on its images: each element's edgelets coloured by state,
// as in paper 000's figures 15, 17 and 27: matched green, considered but unmatched red,
// not considered (hidden or parasitic) grey.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "cadinspect/inspect/assembly/assembly_inspection.h"

namespace cadinspect {

// A colour copy of grey with the given element views drawn (all from the same view).
cv::Mat DrawEdgelets(const cv::Mat& grey, const std::vector<const ElementView*>& views, int radius = 1);

}  // namespace cadinspect
