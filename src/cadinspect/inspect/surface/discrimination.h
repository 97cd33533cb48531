// Discrimination of abnormal surface points from their pixel-value transitions over a
// turn of the table (the paper's "Abnormality Discrimination", eq. 4-5; Kaichi et al.
// 2018).
//
// Input: one surface's transitions, points x frames: row i holds the grey values f_i(t)
// of surface point i in D frames taken every alpha degrees. `periodic` is true when the
// frames cover the whole turn (D = 360 / alpha), so that smoothing and the Fourier
// series wrap around; false when the surface is seen over part of the turn only: then
// the smoothing replicates the border values and the Fourier series is that of the
// window (no longer invariant to where in the window a feature lies).
//
// Method (the paper's):
//  - eq. 4: g_i = f_i smoothed along t by a sampled Gaussian of sigma_frames frames;
//  - eq. 5: the Fourier coefficients of g_i over its D frames,
//      a_0 = (1/D) sum_t g(t),
//      a_k = (2/D) sum_t g(t) cos(2 pi k t / D),  b_k = (2/D) sum_t g(t) sin(2 pi k t / D),
//    for 0 <= k < D/2 (so that a pure A cos(2 pi k t / D) + c has a_k = A, a_0 = c), and
//    the feature x_i = {a_0^2, a_1^2 + b_1^2, ..., a_{D/2-1}^2 + b_{D/2-1}^2}, which does
//    not depend on where in the turn the point starts (periodic case). With the paper's
//    colour robustness (weight_by_index) a_k and b_k are multiplied by k first, so the
//    a_0 term, a point's own brightness offset, vanishes;
//  - principal component analysis of all the surface's features; a point is abnormal
//    when its Euclidean distance to the centroid in PCA space exceeds lambda (the paper
//    uses a fixed lambda, e.g. 1500, in its own units: the scale of the coefficients
//    above is ours, so a paper lambda does not carry over).
//
// Beyond the paper:
//  (a) the centroid is robust by default: the coordinate-wise median (or a trimmed mean)
//      of the points in PCA space, so that the defects do not pull it towards themselves;
//  (b) with lambda <= 0, lambda is set from the spread of the surface's own distances:
//      lambda = median(d) + lambda_mads * 1.4826 * MAD(d). The default 10 flags no point
//      of the seeded pure-noise surfaces of 5000 points in the tests (largest normalised
//      distance 7.6 over 360 and 120 frames and 40-frame windows at sigma 1, 360 frames
//      at sigma 0 and 2). The feature is a sum of squared amplitudes, so the distances of
//      noise have a heavy right tail when few components carry the variance: short
//      transitions without smoothing (about 20 frames) reach 16; raise lambda_mads there;
//  (c) points whose transition has a value that is not finite (NaN: not visible in some
//      frame), and all points of a surface seen in fewer than min_frames frames, are not
//      judged: they are kUninspected, take no part in the PCA, the centroid or the
//      spread, and are counted apart.
//
//  (d) with normalize_gain, each transition is divided by its mean before smoothing: a
//      surface's own colour differences scale the diffuse light a point reflects (a
//      gain, which the k-weighting alone does not remove); the features are then
//      relative, and glints, which the albedo does not scale, stand out more on dark
//      points.
//
// Not modelled: curved surfaces whose normal points differ in their transitions' shape.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace cadinspect {

enum class SurfaceCentroid {
  kMedian,       // coordinate-wise median in PCA space
  kTrimmedMean,  // coordinate-wise mean of the middle values (trim_fraction cut each end)
  kMean,         // the plain mean (the paper's centroid)
};

struct DiscriminationOptions {
  double sigma_frames = 1.0;        // eq. 4 Gaussian along t, in frames, <= 1000; 0 = off
  double radius_sigmas = 4.0;       // kernel truncated at ceil(this * sigma) frames, (0, 10]
  bool weight_by_index = true;      // multiply a_k, b_k by k (removes each point's offset)
  bool normalize_gain = true;       // divide each transition by its mean first ((d) above)
  int max_harmonic = 0;             // highest k in the feature (k < D/2 always); 0 = no cap
  double variance_fraction = 0.95;  // keep principal components up to this cumulative
                                    // fraction of the variance, (0, 1]
  int max_components = 0;           // and at most this many; 0 = no cap
  SurfaceCentroid centroid = SurfaceCentroid::kMedian;
  double trim_fraction = 0.25;    // kTrimmedMean: fraction cut at each end, [0, 0.5)
  double lambda = 0;              // fixed threshold on the distance (> 0); <= 0: from spread
  double lambda_mads = 10.0;      // lambda = median(d) + this * 1.4826 MAD(d) (lambda <= 0);
                                  // see (b) above for how the default was chosen
  int min_frames = 4;             // a surface seen in fewer frames is not judged, >= 2
  int min_inspected_points = 10;  // fewer inspected points are no population to judge
                                  // against: none is judged, >= 2

  void Check() const;  // InputError("<options>", field, ...)
};

enum class PointStatus : std::uint8_t { kNormal, kAbnormal, kUninspected };

struct DiscriminationResult {
  std::vector<PointStatus> status;  // per point (row)
  std::vector<double> distance;     // to the centroid in PCA space; NaN when uninspected
  double lambda = 0;                // the threshold used
  bool lambda_from_spread = false;  // lambda was set from median + lambda_mads spread
  int feature_dimension = 0;        // harmonics in the feature, min(ceil(D/2), cap + 1)
  int components = 0;               // principal components kept
  double explained_variance = 0;    // their fraction of the features' total variance
  int points = 0;                   // rows
  int inspected = 0;                // judged: normal + abnormal
  int abnormal = 0;
  int uninspected = 0;         // points - inspected
  double distance_median = 0;  // of the inspected points' distances
  double distance_mad = 0;     // median absolute deviation from it (unscaled)
  std::string message;         // why nothing was judged; empty otherwise
};

// eq. 4: each row smoothed along the columns by the sampled Gaussian exp(-j^2 / 2 sigma^2),
// |j| <= ceil(radius_sigmas * sigma), normalised to sum 1; wrapping around (periodic) or
// replicating the end values. CV_64F, same size; sigma_frames = 0 returns a copy.
// transitions: CV_32F or CV_64F, one channel. Throws InputError("<transitions>", ...).
cv::Mat SmoothTransitions(const cv::Mat& transitions, bool periodic,
                          const DiscriminationOptions& options = {});

// eq. 4-5: per row, the feature vector {(k) a_k^2 + (k) b_k^2} of the smoothed transition
// for k = 0 .. feature_dimension - 1, as CV_64F points x feature_dimension. Rows with a
// value that is not finite get NaN features.
cv::Mat TransitionFeatures(const cv::Mat& transitions, bool periodic,
                           const DiscriminationOptions& options = {});

// PCA, centroid, distances and threshold on given features (points x dimension, CV_64F
// or CV_32F); a row with a value that is not finite is uninspected.
DiscriminationResult DiscriminateFeatures(const cv::Mat& features,
                                          const DiscriminationOptions& options = {});

// The whole chain for one surface: TransitionFeatures, then DiscriminateFeatures; all
// points uninspected when the surface has fewer than min_frames frames.
DiscriminationResult DiscriminateSurface(const cv::Mat& transitions, bool periodic,
                                         const DiscriminationOptions& options = {});

struct PrecisionRecall {
  double lambda = 0;
  int true_positives = 0;   // truly abnormal, distance > lambda
  int false_positives = 0;  // truly normal, distance > lambda
  int false_negatives = 0;  // truly abnormal, distance <= lambda
  double precision = 0;     // TP / (TP + FP); NaN when nothing is flagged
  double recall = 0;        // TP / (TP + FN); NaN when nothing is truly abnormal
  double f_measure = 0;     // 2 P R / (P + R); 0 when P + R = 0, NaN when either is NaN
};

// Precision and recall of "distance > lambda" against ground truth, for each lambda
// (the paper's table 1). Points with a distance that is not finite (uninspected) are
// left out. Throws InputError("<precision recall>", "truth", ...) when the sizes differ.
std::vector<PrecisionRecall> PrecisionRecallOverLambda(const std::vector<double>& distances,
                                                       const std::vector<bool>& truth,
                                                       const std::vector<double>& lambdas);

}  // namespace cadinspect
