// Inspectable region (paper 003 §4.3.2): the part of a rendered reference where the
// screen faces the camera, reduced to the largest axis-aligned rectangle inside it, so
// that pores far from the camera axis (distorted, their walls hiding the backlight) are
// left out.
//
// A pixel faces the camera when its rendered face normal n (camera frame, unit) has a
// cosine distance 1 - |n . z| <= T1 to the optical axis z (T1 = 0.2 in the paper; the
// paper's "Euclidean distance between u_i and f_u" of unit vectors is sqrt(2 (1 - cos)),
// we use the cosine distance the issue names). Pixels of the pores themselves see the
// backlight or a pore wall, so the mask of facing pixels has a hole at every pore: a
// morphological closing with a disc wider than a pore fills them. The largest inscribed
// rectangle is the classic maximal rectangle of a binary matrix (row histograms and a
// stack, O(W H)).
#pragma once

#include <opencv2/core.hpp>

#include "cadinspect/render/renderer.h"

namespace cadinspect {

struct InspectableRegionOptions {
  double max_cosine_distance = 0.2;  // T1: 1 - |n . z| at most this
  int part = -1;                     // only pixels of this part (RenderBuffers::part_id); -1: any part
  // Diameter (px) of the disc that closes the pore holes; wider than a pore in the image
  // (the paper's pores are about 20 px across). 0 or 1: no closing.
  int closing_diameter_px = 31;
  void Check() const;  // InputError("<options>", field, ...)
};

struct InspectableRegion {
  cv::Mat facing;        // CV_8U 0/1: pixels facing the camera (before closing)
  cv::Mat mask;          // CV_8U 0/1: after closing
  cv::Rect rectangle;    // the largest inscribed rectangle of mask; empty when mask is empty
  int facing_pixels = 0;
  int mask_pixels = 0;
  bool empty() const { return rectangle.area() == 0; }
};

// normal: CV_32FC3 (RenderBuffers::normal); part_id: CV_32S of the same size, or empty
// when options.part is -1 (then background, normal (0, 0, 0), never faces the camera).
InspectableRegion FindInspectableRegion(const cv::Mat& normal, const cv::Mat& part_id,
                                        const InspectableRegionOptions& options = {});
inline InspectableRegion FindInspectableRegion(const RenderBuffers& buffers, const InspectableRegionOptions& options = {}) {
  return FindInspectableRegion(buffers.normal, buffers.part_id, options);
}

// The largest axis-aligned rectangle of non-zero pixels of a CV_8U mask (area in
// pixels). Of equal areas, the one whose bottom row comes first, then the leftmost.
// Empty rectangle for an all-zero mask.
cv::Rect LargestInscribedRectangle(const cv::Mat& mask);

}  // namespace cadinspect
