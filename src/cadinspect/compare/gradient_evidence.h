// Contrast-invariant edge evidence (issue 17): where an image shows an edge of a given
// orientation, judged against the image's own noise, not against fixed thresholds.
//
// The image is smoothed (Gaussian) and differentiated (Sobel). The gradient's noise
// level is estimated per tile from a low quantile of the magnitude (in a tile that is
// mostly flat, the magnitude is Rayleigh-distributed with scale sigma: its q-quantile
// is sigma * sqrt(-2 ln(1 - q))), floored by a minimum, and interpolated between tile
// centres, so that lighting that varies over the image is followed. An edge pixel is a
// local maximum of the magnitude across the gradient direction (non-maximum
// suppression) whose magnitude stands `k_sigma` noise levels above zero.
//
// An edgelet is *supported* when an edge pixel lies on its normal within
// `search_px`, with a gradient orientation within `orientation_tolerance_deg` of the
// normal (either polarity: the part may be brighter or darker than what is behind it).
//
// Chance level (the a contrario null, docs/INSPECTION.md): the same edgelets, displaced
// along their own normals by several distances on both sides and with their normals
// turned, are tested in the same image; the share of those that are supported is the
// local probability that an edgelet of this outline is supported by accident. The
// count of supported edgelets is then judged by the tail of a binomial law with that
// probability; neighbouring edgelets are not independent (an edge is continuous), so
// counts are scaled to independent units of `dependence_px` of outline.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/image_edges.h"

namespace cadinspect {

struct EvidenceOptions {
  double blur_sigma_px = 1.0;              // Gaussian smoothing before the gradient (0: none)
  int noise_tile_px = 48;                  // tile side of the noise estimate
  double noise_quantile = 0.3;             // magnitude quantile per tile that estimates the noise (Rayleigh)
  double min_noise = 0.6;                  // floor of the gradient noise level (Sobel units of 8-bit grey)
  double k_sigma = 3.0;                    // an edge's gradient stands this many noise levels above zero
  double search_px = 3.0;                  // an edge pixel this far along the normal supports an edgelet
  double orientation_tolerance_deg = 22.5; // gradient vs normal (either polarity)
  std::vector<double> chance_shifts_px = {8, 12, 16};  // displacements along the normals for the chance level (both sides)
  std::vector<double> chance_turns_deg = {45, 90, 135};  // normal turns for the chance level
  double dependence_px = 6.0;              // outline length per independent support test
  double min_chance = 0.01;                // floor of the chance level

  void Check() const;  // InputError("<options>", field, ...)
};

struct GradientEvidence {
  cv::Mat gx, gy;       // CV_32F Sobel gradient of the smoothed image
  cv::Mat magnitude;    // CV_32F
  cv::Mat noise;        // CV_32F per-pixel gradient noise level (interpolated between tiles)
  cv::Mat edges;        // CV_8U, 255 on an edge pixel (local maximum above k_sigma * noise)
  double median_noise = 0;  // median of the tile noise levels (for reports)

  int width() const { return edges.cols; }
  int height() const { return edges.rows; }
  bool IsEdge(int x, int y) const { return edges.at<std::uint8_t>(y, x) != 0; }
  // As ImageEdges (gradient + edge map) for the code that matches along normals.
  ImageEdges AsImageEdges() const { return {edges, gx, gy}; }
};

// grey: 8-bit, one channel.
GradientEvidence ComputeGradientEvidence(const cv::Mat& grey, const EvidenceOptions& options = {});

// The signed offset (px, nearest first) of the edge pixel supporting an edgelet at
// `pixel` with image normal `normal`, or NaN when none.
double SupportOffset(const GradientEvidence& evidence, const Eigen::Vector2d& pixel, const Eigen::Vector2d& normal,
                     double search_px, double cos_tolerance);

struct SupportCount {
  int tested = 0;       // edgelets tested
  int supported = 0;    // of them supported
  double chance = 0;    // probability that one is supported by accident (displaced copies)
  int chance_tested = 0;     // displaced edgelets tested for the chance level
  int chance_supported = 0;  // of them supported
};

// Support of the given projected edgelets (only those with use[i] != 0), and the chance
// level from their displaced copies. supported_out (optional) gets 1 per supported
// edgelet, in the order of `edgelets`.
SupportCount CountSupport(const GradientEvidence& evidence, const std::vector<ProjectedEdgelet>& edgelets,
                          const std::vector<std::uint8_t>& use, const EvidenceOptions& options,
                          std::vector<std::uint8_t>* supported_out = nullptr);

// What one edgelet's tests gave; CountSupport pools these, and so can any grouping of
// the same edgelets (PoolSupport) without testing them again.
struct EdgeletSupport {
  bool tested = false;
  bool supported = false;
  int chance_tested = 0;
  int chance_supported = 0;
};
std::vector<EdgeletSupport> SupportOfEdgelets(const GradientEvidence& evidence,
                                              const std::vector<ProjectedEdgelet>& edgelets,
                                              const std::vector<std::uint8_t>& use, const EvidenceOptions& options);
// The edgelets with use[i] pooled as CountSupport pools them (its answer for that `use`
// when `each` was computed for a superset of it).
SupportCount PoolSupport(const std::vector<EdgeletSupport>& each, const std::vector<std::uint8_t>& use,
                         const EvidenceOptions& options);

// Share of the edgelets supported beyond chance, (k/n - p) / (1 - p) clamped to 0..1;
// 0 when nothing was tested.
double ShareBeyondChance(int tested, int supported, double chance);
inline double ShareBeyondChance(const SupportCount& count) {
  return ShareBeyondChance(count.tested, count.supported, count.chance);
}

// log10 P[X >= k] for X ~ Binomial(n, p) (0 for k <= 0).
double Log10BinomialTail(int n, int k, double p);

// The independent units one edgelet counts for, edgelets `spacing_px` apart along an
// outline (min(1, spacing / dependence_px); a spacing of 0, every edgelet, counts as 1 px).
double UnitsPerEdgelet(double spacing_px, const EvidenceOptions& options);

// log10 of the number of false alarms of `supported` of `tested` edgelets at chance
// level `chance`, with the counts scaled to independent units (spacing_px / dependence_px)
// and `tests` the number of tests made (elements x views).
double Log10Nfa(double tested, double supported, double chance, double units_per_edgelet, double tests);

}  // namespace cadinspect
