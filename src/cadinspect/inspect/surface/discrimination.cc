#include "cadinspect/inspect/surface/discrimination.h"

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/statistics.h"

namespace cadinspect {
namespace {

constexpr char kOptions[] = "<options>";
constexpr char kTransitions[] = "<transitions>";
constexpr char kFeatures[] = "<features>";
constexpr char kPrecisionRecall[] = "<precision recall>";

// The MAD of a normal distribution times this is its standard deviation.
constexpr double kMadToSigma = 1.4826;
// Floor on the distance spread, relative to the features' rms norm: a surface of
// identical points has MAD 0, and round-off alone must not exceed the threshold.
constexpr double kRelativeSpreadFloor = 1e-9;
// Eigenvalues below this fraction of the largest are round-off, not variance.
constexpr double kRelativeEigenFloor = 1e-12;
// Variance below this fraction of the features' mean squared norm is round-off too.
constexpr double kRoundOffVariance = 1e-24;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

cv::Mat ToDouble(const cv::Mat& input, const char* file) {
  if (input.empty()) throw InputError(file, "size", "expected at least one row and one column");
  if (input.channels() != 1 || (input.depth() != CV_32F && input.depth() != CV_64F)) {
    throw InputError(file, "type", "expected a one-channel CV_32F or CV_64F matrix");
  }
  if (input.dims != 2) throw InputError(file, "size", "expected a two-dimensional matrix");
  cv::Mat output;
  input.convertTo(output, CV_64F);
  return output;
}

bool RowFinite(const cv::Mat& matrix, int row) {
  const double* values = matrix.ptr<double>(row);
  for (int column = 0; column < matrix.cols; ++column) {
    if (!std::isfinite(values[column])) return false;
  }
  return true;
}


// Mean of the values between the trim_fraction quantiles at each end (reordered).
double TrimmedMean(std::vector<double>& values, double trim_fraction) {
  std::sort(values.begin(), values.end());
  const size_t cut = static_cast<size_t>(std::floor(trim_fraction * values.size()));
  const size_t begin = std::min(cut, (values.size() - 1) / 2);
  const size_t end = values.size() - begin;
  double sum = 0;
  for (size_t i = begin; i < end; ++i) sum += values[i];
  return sum / static_cast<double>(end - begin);
}

// The smoothing as a sparse operator: output(t) = sum weight * input(source) over
// entries [offsets[t], offsets[t + 1]), one per distinct source frame.
struct SmoothingOperator {
  std::vector<int> offsets;
  std::vector<int> sources;
  std::vector<double> weights;
};

SmoothingOperator BuildSmoothing(int frames, bool periodic, double sigma, double radius_sigmas) {
  SmoothingOperator op;
  op.offsets.push_back(0);
  if (sigma == 0) {
    for (int t = 0; t < frames; ++t) {
      op.sources.push_back(t);
      op.weights.push_back(1.0);
      op.offsets.push_back(static_cast<int>(op.sources.size()));
    }
    return op;
  }
  const int radius = static_cast<int>(std::ceil(radius_sigmas * sigma));
  std::vector<double> kernel(2 * radius + 1);
  double sum = 0;
  for (int j = -radius; j <= radius; ++j) {
    kernel[j + radius] = std::exp(-0.5 * j * j / (sigma * sigma));
    sum += kernel[j + radius];
  }
  for (double& weight : kernel) weight /= sum;
  std::vector<double> accumulator(frames, 0.0);
  for (int t = 0; t < frames; ++t) {
    std::fill(accumulator.begin(), accumulator.end(), 0.0);
    for (int j = -radius; j <= radius; ++j) {
      int source = t + j;
      if (periodic) {
        source %= frames;
        if (source < 0) source += frames;
      } else {
        source = std::clamp(source, 0, frames - 1);
      }
      accumulator[source] += kernel[j + radius];
    }
    for (int source = 0; source < frames; ++source) {
      if (accumulator[source] == 0) continue;
      op.sources.push_back(source);
      op.weights.push_back(accumulator[source]);
    }
    op.offsets.push_back(static_cast<int>(op.sources.size()));
  }
  return op;
}

cv::Mat SmoothDouble(const cv::Mat& transitions, bool periodic,
                     const DiscriminationOptions& options) {
  if (options.sigma_frames == 0) return transitions.clone();
  const SmoothingOperator op =
      BuildSmoothing(transitions.cols, periodic, options.sigma_frames, options.radius_sigmas);
  cv::Mat smoothed(transitions.rows, transitions.cols, CV_64F);
  for (int row = 0; row < transitions.rows; ++row) {
    const double* input = transitions.ptr<double>(row);
    double* output = smoothed.ptr<double>(row);
    for (int t = 0; t < transitions.cols; ++t) {
      double value = 0;
      for (int e = op.offsets[t]; e < op.offsets[t + 1]; ++e)
        value += op.weights[e] * input[op.sources[e]];
      output[t] = value;
    }
  }
  return smoothed;
}

int FeatureDimension(int frames, const DiscriminationOptions& options) {
  const int all = (frames + 1) / 2;  // 0 <= k < D / 2
  return options.max_harmonic > 0 ? std::min(all, options.max_harmonic + 1) : all;
}

}  // namespace

void DiscriminationOptions::Check() const {
  if (!(sigma_frames >= 0 && sigma_frames <= 1000)) {
    throw InputError(kOptions, "sigma_frames", "expected a value in [0, 1000] (0 = off)");
  }
  if (!(radius_sigmas > 0 && radius_sigmas <= 10)) {
    throw InputError(kOptions, "radius_sigmas", "expected a value in (0, 10]");
  }
  if (max_harmonic < 0) throw InputError(kOptions, "max_harmonic", "expected >= 0 (0 = no cap)");
  if (!(variance_fraction > 0 && variance_fraction <= 1)) {
    throw InputError(kOptions, "variance_fraction", "expected a value in (0, 1]");
  }
  if (max_components < 0) {
    throw InputError(kOptions, "max_components", "expected >= 0 (0 = no cap)");
  }
  if (centroid != SurfaceCentroid::kMedian && centroid != SurfaceCentroid::kTrimmedMean &&
      centroid != SurfaceCentroid::kMean) {
    throw InputError(kOptions, "centroid", "expected median, trimmed mean or mean");
  }
  if (!(trim_fraction >= 0 && trim_fraction < 0.5)) {
    throw InputError(kOptions, "trim_fraction", "expected a value in [0, 0.5)");
  }
  if (std::isnan(lambda) || std::isinf(lambda)) {
    throw InputError(kOptions, "lambda", "expected a finite value (<= 0: from the spread)");
  }
  if (!(lambda_mads > 0 && std::isfinite(lambda_mads))) {
    throw InputError(kOptions, "lambda_mads", "expected a finite value > 0");
  }
  if (min_frames < 2) throw InputError(kOptions, "min_frames", "expected >= 2");
  if (min_inspected_points < 2) {
    throw InputError(kOptions, "min_inspected_points", "expected >= 2");
  }
}

cv::Mat SmoothTransitions(const cv::Mat& transitions, bool periodic,
                          const DiscriminationOptions& options) {
  options.Check();
  return SmoothDouble(ToDouble(transitions, kTransitions), periodic, options);
}

// Rows darker than this on average are not divided by their mean (no gain to remove).
constexpr double kMinGainMean = 1e-6;

cv::Mat TransitionFeatures(const cv::Mat& transitions, bool periodic,
                           const DiscriminationOptions& options) {
  options.Check();
  cv::Mat values = ToDouble(transitions, kTransitions);
  const int points = values.rows;
  const int frames = values.cols;
  // Rows that are not finite are zeroed for the transforms and get NaN features.
  std::vector<bool> finite(points);
  for (int row = 0; row < points; ++row) {
    finite[row] = RowFinite(values, row);
    if (!finite[row]) {
      values.row(row).setTo(0.0);
    } else if (options.normalize_gain) {
      const double mean = cv::mean(values.row(row))[0];
      if (mean > kMinGainMean) values.row(row) /= mean;
    }
  }
  const cv::Mat smoothed = SmoothDouble(values, periodic, options);
  // F_k = sum_t g(t) exp(-2 pi i k t / D) = D a_k / 2 - i D b_k / 2 (k >= 1), D a_0 (k = 0).
  cv::Mat spectrum;
  cv::dft(smoothed, spectrum, cv::DFT_ROWS | cv::DFT_COMPLEX_OUTPUT);
  const int dimension = FeatureDimension(frames, options);
  cv::Mat features(points, dimension, CV_64F);
  const double d = static_cast<double>(frames);
  for (int row = 0; row < points; ++row) {
    double* feature = features.ptr<double>(row);
    if (!finite[row]) {
      std::fill(feature, feature + dimension, kNaN);
      continue;
    }
    const cv::Vec2d* f = spectrum.ptr<cv::Vec2d>(row);
    for (int k = 0; k < dimension; ++k) {
      const double scale = (k == 0 ? 1.0 / d : 2.0 / d) * (options.weight_by_index ? k : 1.0);
      const double re = scale * f[k][0];
      const double im = scale * f[k][1];
      feature[k] = re * re + im * im;
    }
  }
  return features;
}

DiscriminationResult DiscriminateFeatures(const cv::Mat& features_in,
                                          const DiscriminationOptions& options) {
  options.Check();
  const cv::Mat features = ToDouble(features_in, kFeatures);
  DiscriminationResult result;
  result.points = features.rows;
  result.feature_dimension = features.cols;
  result.status.assign(features.rows, PointStatus::kUninspected);
  result.distance.assign(features.rows, kNaN);
  std::vector<int> rows;
  for (int row = 0; row < features.rows; ++row) {
    if (RowFinite(features, row)) rows.push_back(row);
  }
  const int n = static_cast<int>(rows.size());
  if (n < options.min_inspected_points) {
    result.uninspected = result.points;
    result.message = std::to_string(n) + " points with finite features, fewer than " +
                     "min_inspected_points (" + std::to_string(options.min_inspected_points) + ")";
    return result;
  }
  const int dimension = features.cols;
  RowMatrix x(n, dimension);
  for (int i = 0; i < n; ++i) {
    x.row(i) = Eigen::Map<const Eigen::RowVectorXd>(features.ptr<double>(rows[i]), dimension);
  }
  const double rms_norm = std::sqrt(x.squaredNorm() / n);
  const Eigen::RowVectorXd mean = x.colwise().mean();
  x.rowwise() -= mean;

  // Principal components: eigenvectors of the covariance, largest variance first.
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(dimension, dimension);
  covariance.selfadjointView<Eigen::Lower>().rankUpdate(x.transpose(), 1.0 / std::max(n - 1, 1));
  covariance.triangularView<Eigen::StrictlyUpper>() = covariance.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(covariance);
  CADINSPECT_CHECK(solver.info() == Eigen::Success) << "PCA eigen decomposition failed";
  const Eigen::VectorXd eigenvalues = solver.eigenvalues().reverse().cwiseMax(0.0);
  const Eigen::MatrixXd eigenvectors = solver.eigenvectors().rowwise().reverse();
  const double total = eigenvalues.sum();
  const double top = eigenvalues.size() > 0 ? eigenvalues(0) : 0.0;
  int kept = 0;
  double cumulative = 0;
  const int cap =
      options.max_components > 0 ? std::min(options.max_components, dimension) : dimension;
  // Round-off variance: relative to the largest eigenvalue, and to the features' scale
  // (identical points have only round-off, largest eigenvalue included).
  const double eigen_floor =
      std::max(kRelativeEigenFloor * top, kRoundOffVariance * rms_norm * rms_norm);
  while (kept < cap && total > 0 && eigenvalues(kept) > eigen_floor) {
    cumulative += eigenvalues(kept);
    ++kept;
    if (cumulative >= options.variance_fraction * total) break;
  }
  result.components = kept;
  result.explained_variance = total > 0 ? cumulative / total : 0.0;
  const RowMatrix projected = x * eigenvectors.leftCols(kept);

  // Centroid in PCA space.
  Eigen::RowVectorXd centroid = Eigen::RowVectorXd::Zero(kept);
  if (options.centroid != SurfaceCentroid::kMean) {
    std::vector<double> column(n);
    for (int c = 0; c < kept; ++c) {
      for (int i = 0; i < n; ++i) column[i] = projected(i, c);
      centroid(c) = options.centroid == SurfaceCentroid::kMedian
                        ? Median(column)
                        : TrimmedMean(column, options.trim_fraction);
    }
  }  // the mean of centred projections is 0

  std::vector<double> distances(n);
  for (int i = 0; i < n; ++i) {
    distances[i] = (projected.row(i) - centroid).norm();
    result.distance[rows[i]] = distances[i];
  }
  std::vector<double> scratch = distances;
  result.distance_median = Median(scratch);
  for (double& value : scratch) value = std::abs(value - result.distance_median);
  result.distance_mad = Median(scratch);
  if (options.lambda > 0) {
    result.lambda = options.lambda;
  } else {
    const double spread =
        std::max(kMadToSigma * result.distance_mad,
                 kRelativeSpreadFloor * rms_norm + std::numeric_limits<double>::min());
    result.lambda = result.distance_median + options.lambda_mads * spread;
    result.lambda_from_spread = true;
  }
  for (int i = 0; i < n; ++i) {
    const bool abnormal = distances[i] > result.lambda;
    result.status[rows[i]] = abnormal ? PointStatus::kAbnormal : PointStatus::kNormal;
    result.abnormal += abnormal ? 1 : 0;
  }
  result.inspected = n;
  result.uninspected = result.points - n;
  return result;
}

DiscriminationResult DiscriminateSurface(const cv::Mat& transitions, bool periodic,
                                         const DiscriminationOptions& options) {
  options.Check();
  if (!transitions.empty() && transitions.cols < options.min_frames) {
    ToDouble(transitions, kTransitions);  // the type is still checked
    DiscriminationResult result;
    result.points = transitions.rows;
    result.uninspected = transitions.rows;
    result.status.assign(transitions.rows, PointStatus::kUninspected);
    result.distance.assign(transitions.rows, kNaN);
    result.message = "the surface is seen in " + std::to_string(transitions.cols) +
                     " frames, fewer than min_frames (" + std::to_string(options.min_frames) + ")";
    return result;
  }
  DiscriminationResult result =
      DiscriminateFeatures(TransitionFeatures(transitions, periodic, options), options);
  return result;
}

std::vector<PrecisionRecall> PrecisionRecallOverLambda(const std::vector<double>& distances,
                                                       const std::vector<bool>& truth,
                                                       const std::vector<double>& lambdas) {
  if (truth.size() != distances.size()) {
    throw InputError(kPrecisionRecall, "truth",
                     "expected one label per distance (" + std::to_string(distances.size()) +
                         "), got " + std::to_string(truth.size()));
  }
  std::vector<PrecisionRecall> table;
  table.reserve(lambdas.size());
  for (const double lambda : lambdas) {
    PrecisionRecall entry;
    entry.lambda = lambda;
    for (size_t i = 0; i < distances.size(); ++i) {
      if (!std::isfinite(distances[i])) continue;
      const bool flagged = distances[i] > lambda;
      if (truth[i] && flagged) ++entry.true_positives;
      if (!truth[i] && flagged) ++entry.false_positives;
      if (truth[i] && !flagged) ++entry.false_negatives;
    }
    const int flagged = entry.true_positives + entry.false_positives;
    const int positives = entry.true_positives + entry.false_negatives;
    entry.precision = flagged > 0 ? static_cast<double>(entry.true_positives) / flagged : kNaN;
    entry.recall = positives > 0 ? static_cast<double>(entry.true_positives) / positives : kNaN;
    if (std::isnan(entry.precision) || std::isnan(entry.recall)) {
      entry.f_measure = kNaN;
    } else if (entry.precision + entry.recall == 0) {
      entry.f_measure = 0;
    } else {
      entry.f_measure = 2 * entry.precision * entry.recall / (entry.precision + entry.recall);
    }
    table.push_back(entry);
  }
  return table;
}

}  // namespace cadinspect
