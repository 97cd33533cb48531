#include "cadinspect/camera/telecentric_calibration.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <sstream>
#include <tuple>
#include <utility>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/statistics.h"

namespace cadinspect {
namespace {

constexpr char kCalibration[] = "<calibration>";
constexpr char kTableCentre[] = "<table centre>";

// Board points farther than this from Z = 0 (relative to 1 + the board's extent) make
// the board non-planar.
constexpr double kPlanarTolerance = 1e-9;
// Ratio of the singular values of the board's point spread (or of a view's affine map)
// below which the points are taken to lie on one line.
constexpr double kCollinearRatio = 1e-6;
// Separating fx from fy needs views whose camera-facing normals lean in different
// directions: the Gauss-Newton normal matrix of the orthonormality constraints has rows
// ~ (r23^2, r13^2) per view. Below these eigenvalues (relative, absolute) the views do
// not determine fx / fy: a board turning on a table gives a relative one near 1e-7 at
// 0.1 px noise (0 without noise), a varied set of tilts near 0.1.
constexpr double kMinSplitConditioning = 1e-5;
constexpr double kMinSplitInformation = 1e-6;
// Measurement noise below this is not credible; floors the ellipse residuals so that
// exact tracks do not get infinite weights.
constexpr double kMinEllipseNoisePx = 1e-3;
// Levenberg-Marquardt damping bounds.
constexpr double kInitialDamping = 1e-3;
constexpr double kMaxDamping = 1e12;

enum class DampedStep { kMoved, kSmallStep, kNoDescent };

// One Levenberg-Marquardt iteration on the normal equations (J^T J, J^T r): Marquardt's
// scaling by the diagonal, floored (a parameter without first-order effect, such as a
// frontal view's tilt or a circle's angle, has a zero there), the damping raised until a
// step lowers the cost. small(step) ends it (converged); evaluate(step) returns the cost
// after the step (infinity for an invalid one), keeping what accept() then commits.
template <typename Matrix, typename Vector, typename Small, typename Evaluate, typename Accept>
DampedStep TryDampedStep(const Matrix& normal, const Vector& gradient, double* cost, double* damping,
                         const Small& small, const Evaluate& evaluate, const Accept& accept) {
  const Vector diagonal = normal.diagonal().cwiseMax(1e-12 * normal.diagonal().maxCoeff());
  while (true) {
    Matrix damped = normal;
    damped.diagonal() += *damping * diagonal;
    const Vector step = -damped.ldlt().solve(gradient);
    if (small(step)) return DampedStep::kSmallStep;
    const double new_cost = evaluate(step);
    if (new_cost < *cost) {
      accept();
      *cost = new_cost;
      *damping = std::max(*damping / 10, 1e-12);
      return DampedStep::kMoved;
    }
    *damping *= 10;
    if (*damping > kMaxDamping) return DampedStep::kNoDescent;
  }
}

std::string Indexed(const char* name, size_t index) {
  return std::string(name) + "[" + std::to_string(index) + "]";
}

std::string Number(double value) {
  std::ostringstream stream;
  stream << value;
  return stream.str();
}


// Median and 1.4826 * median absolute deviation (the normal sigma for normal data).
std::pair<double, double> MedianAndSpread(const std::vector<double>& values) {
  return {Median(values), 1.4826 * MedianAbsoluteDeviation(values)};
}

Eigen::Matrix3d MirrorRotation(const Eigen::Matrix3d& rotation) {
  const Eigen::DiagonalMatrix<double, 3> mirror(1.0, 1.0, -1.0);
  return mirror * rotation * mirror;
}

// Picks the one of R and D R D whose camera-facing board normal leans towards `hint`.
Eigen::Matrix3d ApplyFacingHint(const Eigen::Matrix3d& rotation, const Eigen::Vector2d& hint) {
  const Eigen::Vector3d normal = rotation.col(2);
  const Eigen::Vector3d facing = normal.z() < 0 ? normal : Eigen::Vector3d(-normal);
  // Mirroring negates the facing normal's (x, y) and keeps its z.
  return facing.head<2>().dot(hint) < 0 ? MirrorRotation(rotation) : rotation;
}

// ---------------------------------------------------------------------------------
// Calibration input.

struct ViewAffine {
  Eigen::Matrix2d linear;  // A: pixels per board millimetre
  Eigen::Vector2d offset;  // b: pixel of the board origin
};

void CheckFinite(const Eigen::Ref<const Eigen::VectorXd>& value, const char* name, size_t view,
                 size_t point) {
  if (!value.allFinite()) {
    throw InputError(kCalibration, Indexed(name, view),
                     "expected finite coordinates (point " + std::to_string(point) + " is not)");
  }
}

// Checks the input (throws InputError naming the argument) and fits each view's affine map.
std::vector<ViewAffine> CheckAndFitViews(
    const std::vector<std::vector<Eigen::Vector3d>>& board_points,
    const std::vector<std::vector<Eigen::Vector2d>>& image_points, int width, int height) {
  if (width <= 0) throw InputError(kCalibration, "width", "expected > 0, got " + Number(width));
  if (height <= 0) {
    throw InputError(kCalibration, "height", "expected > 0, got " + Number(height));
  }
  if (board_points.empty()) {
    throw InputError(kCalibration, "board_points", "expected at least one view");
  }
  if (image_points.size() != board_points.size()) {
    throw InputError(kCalibration, "image_points",
                     "expected as many views as board_points (" +
                         std::to_string(board_points.size()) + "), got " +
                         std::to_string(image_points.size()));
  }
  std::vector<ViewAffine> affines;
  affines.reserve(board_points.size());
  for (size_t view = 0; view < board_points.size(); ++view) {
    const auto& board = board_points[view];
    const auto& image = image_points[view];
    if (image.size() != board.size()) {
      throw InputError(kCalibration, Indexed("image_points", view),
                       "expected as many points as board_points[" + std::to_string(view) + "] (" +
                           std::to_string(board.size()) + "), got " + std::to_string(image.size()));
    }
    if (board.size() < 4) {
      throw InputError(kCalibration, Indexed("board_points", view),
                       "expected at least 4 points, got " + std::to_string(board.size()));
    }
    double extent = 0;
    for (size_t point = 0; point < board.size(); ++point) {
      CheckFinite(board[point], "board_points", view, point);
      CheckFinite(image[point], "image_points", view, point);
      extent = std::max({extent, std::abs(board[point].x()), std::abs(board[point].y())});
    }
    for (size_t point = 0; point < board.size(); ++point) {
      if (std::abs(board[point].z()) > kPlanarTolerance * (1.0 + extent)) {
        throw InputError(kCalibration, Indexed("board_points", view),
                         "expected a planar board, Z = 0 in its frame (point " +
                             std::to_string(point) + " has Z = " + Number(board[point].z()) + ")");
      }
    }
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& point : board) mean += point.head<2>();
    mean /= static_cast<double>(board.size());
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (const auto& point : board) {
      const Eigen::Vector2d centred = point.head<2>() - mean;
      scatter += centred * centred.transpose();
    }
    const Eigen::Vector2d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter)
                                       .eigenvalues()
                                       .cwiseMax(0.0)
                                       .cwiseSqrt();
    if (!(spread(0) > kCollinearRatio * spread(1))) {
      throw InputError(kCalibration, Indexed("board_points", view),
                       "expected points not all on one line");
    }
    const Eigen::Matrix<double, 2, 3> affine = FitPlanarAffine(board, image);
    const Eigen::Matrix2d linear = affine.leftCols<2>();
    const Eigen::Vector2d singular = Eigen::JacobiSVD<Eigen::Matrix2d>(linear).singularValues();
    if (!(singular(1) > kCollinearRatio * singular(0))) {
      throw InputError(kCalibration, Indexed("image_points", view),
                       "expected a board not seen edge-on (the points lie on one line)");
    }
    affines.push_back({linear, affine.col(2)});
  }
  return affines;
}

// ---------------------------------------------------------------------------------
// Closed form.

// Orthonormality of the rotation's first two rows, for B = diag(1/fx, 1/fy) A: B is the
// top-left block of a rotation iff its largest singular value is 1, i.e.
// (1 - s1^2)(1 - s2^2) = 1 - |B|_F^2 + det(B)^2 = 0, bilinear in a = 1/fx^2, c = 1/fy^2.
// Gauss-Newton in (log a, log c) from the square-pixel solution.
std::pair<double, double> SplitFocalLengths(const std::vector<ViewAffine>& affines, double f) {
  double log_a = -2 * std::log(f), log_c = log_a;
  auto evaluate = [&](double la, double lc, Eigen::Matrix2d* normal, Eigen::Vector2d* gradient) {
    const double a = std::exp(la), c = std::exp(lc);
    double sum = 0;
    if (normal) normal->setZero();
    if (gradient) gradient->setZero();
    for (const auto& view : affines) {
      const double p = view.linear.row(0).squaredNorm();
      const double q = view.linear.row(1).squaredNorm();
      const double d2 = std::pow(view.linear.determinant(), 2);
      const double residual = 1 - a * p - c * q + a * c * d2;
      sum += residual * residual;
      const Eigen::Vector2d row(a * (-p + c * d2), c * (-q + a * d2));  // d / d log
      if (normal) *normal += row * row.transpose();
      if (gradient) *gradient += row * residual;
    }
    return sum;
  };
  Eigen::Matrix2d normal;
  Eigen::Vector2d gradient;
  double cost = evaluate(log_a, log_c, &normal, &gradient);
  const Eigen::Vector2d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(normal).eigenvalues();
  if (!(eigenvalues(0) > kMinSplitConditioning * eigenvalues(1)) ||
      !(eigenvalues(0) > kMinSplitInformation)) {
    throw InputError(kCalibration, "square_pixels",
                     "expected true for these views: the boards' normals all lean the same "
                     "way in the image (as on a turntable) or not at all, which cannot "
                     "separate fx from fy");
  }
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Vector2d step = -normal.ldlt().solve(gradient);
    // Backtrack: the constraints are bilinear, a full step can overshoot far from truth.
    double new_cost = std::numeric_limits<double>::infinity();
    for (int halving = 0; halving < 20; ++halving, step *= 0.5) {
      new_cost = evaluate(log_a + step(0), log_c + step(1), nullptr, nullptr);
      if (new_cost <= cost) break;
    }
    if (!(new_cost <= cost)) break;
    log_a += step(0);
    log_c += step(1);
    cost = evaluate(log_a, log_c, &normal, &gradient);
    if (step.cwiseAbs().maxCoeff() < 1e-15) break;
  }
  return {std::exp(-0.5 * log_a), std::exp(-0.5 * log_c)};
}

// The rotation whose top-left block is diag(1/fx, 1/fy) A, the third components of its
// first two rows from their unit length, their signs from the rows' orthogonality and
// the facing hint.
Eigen::Matrix3d RotationFromAffine(const Eigen::Matrix2d& linear, double fx, double fy,
                                   const Eigen::Vector2d& hint) {
  const Eigen::Vector2d b1 = linear.row(0).transpose() / fx;
  const Eigen::Vector2d b2 = linear.row(1).transpose() / fy;
  // Noise can push a row's length over 1: clamp to a frontal row.
  const double s13 = std::sqrt(std::max(0.0, 1 - b1.squaredNorm()));
  const double s23 = std::sqrt(std::max(0.0, 1 - b2.squaredNorm()));
  const double dot = b1.dot(b2);  // r13 * r23 = -dot
  double r13, r23;
  // The larger one positive (the facing hint settles the pair's overall sign), the
  // smaller one's sign from their product: decided by the larger, better-known one.
  if (s13 >= s23) {
    r13 = s13;
    r23 = dot > 0 ? -s23 : s23;
  } else {
    r23 = s23;
    r13 = dot > 0 ? -s13 : s13;
  }
  const Eigen::Vector3d r1(b1.x(), b1.y(), r13);
  const Eigen::Vector3d r2(b2.x(), b2.y(), r23);
  Eigen::Matrix3d rows;
  rows.row(0) = r1.transpose();
  rows.row(1) = r2.transpose();
  rows.row(2) = r1.cross(r2).transpose();
  const Eigen::Matrix3d rotation =
      Rigid3::FromNoisyRotation(rows, Eigen::Vector3d::Zero()).rotation();
  return ApplyFacingHint(rotation, hint);
}

// ---------------------------------------------------------------------------------
// Refinement.

struct CalibrationState {
  double fx = 0, fy = 0;
  std::vector<Eigen::Matrix3d> rotations;     // cam_from_board
  std::vector<Eigen::Vector2d> translations;  // (tx, ty) in the camera frame, mm
};

struct Problem {
  const std::vector<std::vector<Eigen::Vector3d>>& board_points;
  const std::vector<std::vector<Eigen::Vector2d>>& image_points;
  double cx, cy;
  bool square_pixels;

  int IntrinsicCount() const { return square_pixels ? 1 : 2; }
  int ParameterCount() const {
    return IntrinsicCount() + 5 * static_cast<int>(board_points.size());
  }
  int PointCount() const {
    int count = 0;
    for (const auto& view : board_points) count += static_cast<int>(view.size());
    return count;
  }

  // Sum of squared pixel errors, per view too (may be null).
  double Cost(const CalibrationState& state, std::vector<double>* view_costs) const {
    double total = 0;
    if (view_costs) view_costs->assign(board_points.size(), 0.0);
    for (size_t view = 0; view < board_points.size(); ++view) {
      double sum = 0;
      for (size_t i = 0; i < board_points[view].size(); ++i) {
        const Eigen::Vector3d q = state.rotations[view] * board_points[view][i];
        const double du =
            state.fx * (q.x() + state.translations[view].x()) + cx - image_points[view][i].x();
        const double dv =
            state.fy * (q.y() + state.translations[view].y()) + cy - image_points[view][i].y();
        sum += du * du + dv * dv;
      }
      if (view_costs) (*view_costs)[view] = sum;
      total += sum;
    }
    return total;
  }

  // Gauss-Newton normal equations J^T J, J^T r. Parameters: f (square) or fx, fy; then
  // per view a left rotation increment (3) and (tx, ty).
  void Normal(const CalibrationState& state, Eigen::MatrixXd* normal,
              Eigen::VectorXd* gradient) const {
    const int count = ParameterCount();
    normal->setZero(count, count);
    gradient->setZero(count);
    const int fy_index = square_pixels ? 0 : 1;
    auto add = [&](const std::array<int, 5>& index, const std::array<double, 5>& value,
                   double residual) {
      for (int i = 0; i < 5; ++i) {
        (*gradient)(index[i]) += value[i] * residual;
        for (int j = 0; j < 5; ++j) (*normal)(index[i], index[j]) += value[i] * value[j];
      }
    };
    for (size_t view = 0; view < board_points.size(); ++view) {
      const int base = IntrinsicCount() + 5 * static_cast<int>(view);
      const Eigen::Vector2d& t = state.translations[view];
      for (size_t i = 0; i < board_points[view].size(); ++i) {
        const Eigen::Vector3d q = state.rotations[view] * board_points[view][i];
        const double du = state.fx * (q.x() + t.x()) + cx - image_points[view][i].x();
        const double dv = state.fy * (q.y() + t.y()) + cy - image_points[view][i].y();
        // d(q + w x q)/dw: x row (0, qz, -qy), y row (-qz, 0, qx).
        add({0, base, base + 1, base + 2, base + 3},
            {q.x() + t.x(), 0.0, state.fx * q.z(), -state.fx * q.y(), state.fx}, du);
        add({fy_index, base, base + 1, base + 2, base + 4},
            {q.y() + t.y(), -state.fy * q.z(), 0.0, state.fy * q.x(), state.fy}, dv);
      }
    }
  }

  // state + step; false when the focal lengths would not stay positive.
  bool Apply(const CalibrationState& state, const Eigen::VectorXd& step,
             CalibrationState* moved) const {
    *moved = state;
    moved->fx += step(0);
    moved->fy += square_pixels ? step(0) : step(1);
    if (!(moved->fx > 0 && moved->fy > 0)) return false;
    for (size_t view = 0; view < board_points.size(); ++view) {
      const int base = IntrinsicCount() + 5 * static_cast<int>(view);
      const Eigen::Vector3d rotation_step = step.segment<3>(base);
      const double angle = rotation_step.norm();
      if (angle > 0) {
        moved->rotations[view] =
            Eigen::AngleAxisd(angle, rotation_step / angle).toRotationMatrix() *
            state.rotations[view];
      }
      moved->translations[view] += step.segment<2>(base + 3);
    }
    return true;
  }

  // Largest step relative to the parameters' scales (f, 1 rad, |t| + 1 mm).
  double RelativeStep(const CalibrationState& state, const Eigen::VectorXd& step) const {
    double largest = std::abs(step(0)) / state.fx;
    if (!square_pixels) largest = std::max(largest, std::abs(step(1)) / state.fy);
    for (size_t view = 0; view < board_points.size(); ++view) {
      const int base = IntrinsicCount() + 5 * static_cast<int>(view);
      largest = std::max(largest, step.segment<3>(base).cwiseAbs().maxCoeff());
      largest = std::max(
          largest, step.segment<2>(base + 3).norm() / (state.translations[view].norm() + 1.0));
    }
    return largest;
  }
};

TelecentricCalibrationResult MakeResult(const Problem& problem, const CalibrationState& state,
                                        int width, int height,
                                        const TelecentricCalibrationOptions& options) {
  TelecentricCalibrationResult result;
  result.camera = Camera::Telecentric(width, height, state.fx, state.fy, problem.cx, problem.cy);
  result.fx = state.fx;
  result.fy = state.fy;
  result.magnification = state.fx * options.pixel_size_mm;
  for (size_t view = 0; view < state.rotations.size(); ++view) {
    // Mirroring keeps every board pixel: choose by the hint after the refinement too,
    // which may cross over between the two near a frontal view.
    const Eigen::Matrix3d rotation = ApplyFacingHint(state.rotations[view], options.facing_hint);
    const Eigen::Vector3d translation(state.translations[view].x(), state.translations[view].y(),
                                      options.standoff_mm);
    result.cam_from_board.push_back(Rigid3::FromNoisyRotation(rotation, translation));
  }
  std::vector<double> view_costs;
  const double cost = problem.Cost(state, &view_costs);
  result.rms_px = std::sqrt(cost / problem.PointCount());
  for (size_t view = 0; view < view_costs.size(); ++view) {
    result.view_rms_px.push_back(
        std::sqrt(view_costs[view] / static_cast<double>(problem.board_points[view].size())));
  }
  return result;
}

CalibrationState ClosedFormState(const std::vector<ViewAffine>& affines, double cx, double cy,
                                 const TelecentricCalibrationOptions& options) {
  // Square pixels: the top-left block of a rotation has singular values 1 and |r33|, so
  // f is the largest singular value of A; averaged over the views.
  double f = 0;
  for (const auto& view : affines) {
    f += Eigen::JacobiSVD<Eigen::Matrix2d>(view.linear).singularValues()(0);
  }
  f /= static_cast<double>(affines.size());
  CalibrationState state;
  state.fx = state.fy = f;
  if (!options.square_pixels) std::tie(state.fx, state.fy) = SplitFocalLengths(affines, f);
  for (const auto& view : affines) {
    state.rotations.push_back(
        RotationFromAffine(view.linear, state.fx, state.fy, options.facing_hint));
    state.translations.emplace_back((view.offset.x() - cx) / state.fx,
                                    (view.offset.y() - cy) / state.fy);
  }
  return state;
}

}  // namespace

void TelecentricCalibrationOptions::Check() const {
  if (!(pixel_size_mm > 0 && std::isfinite(pixel_size_mm))) {
    throw InputError("<options>", "pixel_size_mm", "expected a finite value > 0");
  }
  if (max_iterations < 0) throw InputError("<options>", "max_iterations", "expected >= 0");
  if (!(tolerance > 0 && std::isfinite(tolerance))) {
    throw InputError("<options>", "tolerance", "expected a finite value > 0");
  }
  if (!(function_tolerance >= 0 && function_tolerance < 1)) {
    throw InputError("<options>", "function_tolerance", "expected a value in [0, 1)");
  }
  if (!(standoff_mm > 0 && std::isfinite(standoff_mm))) {
    throw InputError("<options>", "standoff_mm", "expected a finite value > 0");
  }
  if (!facing_hint.allFinite() || facing_hint.norm() == 0) {
    throw InputError("<options>", "facing_hint", "expected a finite, non-zero direction");
  }
}

Eigen::Matrix<double, 2, 3> FitPlanarAffine(const std::vector<Eigen::Vector3d>& board_points,
                                            const std::vector<Eigen::Vector2d>& image_points) {
  CADINSPECT_CHECK_EQ(board_points.size(), image_points.size());
  CADINSPECT_CHECK_GE(board_points.size(), 3u);
  // Centred normal equations: A = S_ux S_xx^-1, b = mean_u - A mean_x.
  const double n = static_cast<double>(board_points.size());
  Eigen::Vector2d board_mean = Eigen::Vector2d::Zero(), image_mean = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < board_points.size(); ++i) {
    board_mean += board_points[i].head<2>();
    image_mean += image_points[i];
  }
  board_mean /= n;
  image_mean /= n;
  Eigen::Matrix2d board_scatter = Eigen::Matrix2d::Zero(), cross = Eigen::Matrix2d::Zero();
  for (size_t i = 0; i < board_points.size(); ++i) {
    const Eigen::Vector2d x = board_points[i].head<2>() - board_mean;
    const Eigen::Vector2d u = image_points[i] - image_mean;
    board_scatter += x * x.transpose();
    cross += u * x.transpose();
  }
  const Eigen::Matrix2d linear = board_scatter.ldlt().solve(cross.transpose()).transpose();
  Eigen::Matrix<double, 2, 3> affine;
  affine.leftCols<2>() = linear;
  affine.col(2) = image_mean - linear * board_mean;
  return affine;
}

Rigid3 MirrorTelecentricPose(const Rigid3& cam_from_board) {
  return Rigid3(MirrorRotation(cam_from_board.rotation()), cam_from_board.translation());
}

TelecentricCalibrationResult TelecentricClosedForm(
    const std::vector<std::vector<Eigen::Vector3d>>& board_points,
    const std::vector<std::vector<Eigen::Vector2d>>& image_points, int width, int height,
    const TelecentricCalibrationOptions& options) {
  TelecentricCalibrationOptions closed_form = options;
  closed_form.max_iterations = 0;
  TelecentricCalibrationResult result = CalibrateTelecentric(board_points, image_points, width, height, closed_form);
  result.fx_std = result.fy_std = 0;
  result.message = "closed form, not refined";
  return result;
}

TelecentricCalibrationResult CalibrateTelecentric(
    const std::vector<std::vector<Eigen::Vector3d>>& board_points,
    const std::vector<std::vector<Eigen::Vector2d>>& image_points, int width, int height,
    const TelecentricCalibrationOptions& options) {
  options.Check();
  const std::vector<ViewAffine> affines =
      CheckAndFitViews(board_points, image_points, width, height);
  const Problem problem{board_points, image_points, width / 2.0 - 0.5, height / 2.0 - 0.5,
                        options.square_pixels};
  CalibrationState state = ClosedFormState(affines, problem.cx, problem.cy, options);
  double cost = problem.Cost(state, nullptr);
  const double initial_rms = std::sqrt(cost / problem.PointCount());

  int iterations = 0;
  bool converged = false;
  std::string message = "max_iterations reached";
  double damping = kInitialDamping;
  Eigen::MatrixXd normal;
  Eigen::VectorXd gradient;
  CalibrationState moved;
  while (iterations < options.max_iterations && !converged) {
    if (cost == 0) {
      converged = true;
      message = "converged: zero reprojection error";
      break;
    }
    ++iterations;
    problem.Normal(state, &normal, &gradient);
    const double before = cost;
    switch (TryDampedStep(
        normal, gradient, &cost, &damping,
        [&](const Eigen::VectorXd& step) { return problem.RelativeStep(state, step) <= options.tolerance; },
        [&](const Eigen::VectorXd& step) {
          return problem.Apply(state, step, &moved) ? problem.Cost(moved, nullptr)
                                                    : std::numeric_limits<double>::infinity();
        },
        [&] { state = std::move(moved); })) {
      case DampedStep::kSmallStep:
        converged = true;
        message = "converged: step below tolerance";
        break;
      case DampedStep::kNoDescent:
        converged = true;
        message = "converged: no step lowers the reprojection error (a minimum within round-off)";
        break;
      case DampedStep::kMoved:
        if (before - cost <= options.function_tolerance * before) {
          converged = true;
          message = "converged: reprojection error change below function_tolerance";
        }
        break;
    }
  }

  TelecentricCalibrationResult result = MakeResult(problem, state, width, height, options);
  result.initial_rms_px = initial_rms;
  result.iterations = iterations;
  result.converged = converged;
  result.message =
      options.max_iterations == 0 ? "closed form, not refined (max_iterations 0)" : message;
  // Standard errors of the intrinsics: sigma^2 (J^T J)^+ with sigma^2 from the residuals.
  const int redundancy = 2 * problem.PointCount() - problem.ParameterCount();
  if (options.max_iterations > 0 && redundancy > 0) {
    problem.Normal(state, &normal, &gradient);
    const double sigma2 = cost / redundancy;
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> decomposition(normal);
    const int intrinsic_count = problem.IntrinsicCount();
    const Eigen::MatrixXd unit = Eigen::MatrixXd::Identity(normal.rows(), intrinsic_count);
    const Eigen::MatrixXd columns = decomposition.solve(unit);
    result.fx_std = std::sqrt(std::max(0.0, sigma2 * columns(0, 0)));
    result.fy_std =
        problem.square_pixels ? result.fx_std : std::sqrt(std::max(0.0, sigma2 * columns(1, 1)));
  }
  return result;
}

// ---------------------------------------------------------------------------------
// Ellipses and the turntable centre.

namespace {

// Centre (2), semi-axes (2), angle of the first axis from +u towards +v.
using EllipseParameters = Eigen::Matrix<double, 5, 1>;

EllipseParameters ParametersOf(const EllipseFit& fit) {
  EllipseParameters parameters;
  parameters << fit.centre_px, fit.semi_axes_px, fit.angle_rad;
  return parameters;
}

// First-order geometric distance of a point from the ellipse: conic value / its gradient.
double SampsonDistance(const EllipseParameters& ellipse, const Eigen::Vector2d& point) {
  const double c = std::cos(ellipse(4)), s = std::sin(ellipse(4));
  const double dx = point.x() - ellipse(0), dy = point.y() - ellipse(1);
  const double x = c * dx + s * dy, y = -s * dx + c * dy;
  const double a2 = ellipse(2) * ellipse(2), b2 = ellipse(3) * ellipse(3);
  const double value = x * x / a2 + y * y / b2 - 1;
  const double gradient = 2 * std::sqrt(x * x / (a2 * a2) + y * y / (b2 * b2));
  // At the very centre the gradient vanishes; keep the distance finite.
  const double floor = 2e-9 / std::max(ellipse(2), ellipse(3));
  return value / std::max(gradient, floor);
}

double SampsonCost(const EllipseParameters& ellipse, const std::vector<Eigen::Vector2d>& points) {
  double cost = 0;
  for (const auto& point : points) cost += std::pow(SampsonDistance(ellipse, point), 2);
  return cost;
}

// d SampsonDistance / d parameters by central differences.
Eigen::Matrix<double, 5, 1> SampsonJacobian(const EllipseParameters& ellipse,
                                            const Eigen::Vector2d& point) {
  const double size = 0.5 * (ellipse(2) + ellipse(3));
  EllipseParameters steps;
  steps << 1e-6 * size, 1e-6 * size, 1e-6 * size, 1e-6 * size, 1e-6;
  Eigen::Matrix<double, 5, 1> row;
  for (int k = 0; k < 5; ++k) {
    EllipseParameters plus = ellipse, minus = ellipse;
    plus(k) += steps(k);
    minus(k) -= steps(k);
    row(k) = (SampsonDistance(plus, point) - SampsonDistance(minus, point)) / (2 * steps(k));
  }
  return row;
}

// Gauss-Newton normal equations of the Sampson distances.
void EllipseNormal(const EllipseParameters& ellipse, const std::vector<Eigen::Vector2d>& points,
                   Eigen::Matrix<double, 5, 5>* normal, Eigen::Matrix<double, 5, 1>* gradient) {
  normal->setZero();
  gradient->setZero();
  for (const auto& point : points) {
    const Eigen::Matrix<double, 5, 1> row = SampsonJacobian(ellipse, point);
    *normal += row * row.transpose();
    *gradient += row * SampsonDistance(ellipse, point);
  }
}

double Rms(const EllipseParameters& ellipse, const std::vector<Eigen::Vector2d>& points) {
  return std::sqrt(SampsonCost(ellipse, points) / static_cast<double>(points.size()));
}

// Concentric ellipses of one shape: centre, minor / major ratio, major axis angle, and per
// track its major semi-axis.
struct Concentric {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double ratio = 1;
  double angle = 0;
  std::vector<double> majors;

  EllipseParameters Ellipse(size_t track) const {
    EllipseParameters ellipse;
    ellipse << centre, majors[track], ratio * majors[track], angle;
    return ellipse;
  }
};

struct ConcentricFit {
  Concentric shape;
  Eigen::Matrix2d centre_covariance_px2 = Eigen::Matrix2d::Zero();
  int iterations = 0;
};

double ConcentricCost(const Concentric& shape,
                      const std::vector<const std::vector<Eigen::Vector2d>*>& tracks) {
  double cost = 0;
  for (size_t k = 0; k < tracks.size(); ++k) cost += SampsonCost(shape.Ellipse(k), *tracks[k]);
  return cost;
}

// Normal equations over (cx, cy, ratio, angle, major_0, major_1, ...).
void ConcentricNormal(const Concentric& shape,
                      const std::vector<const std::vector<Eigen::Vector2d>*>& tracks,
                      Eigen::MatrixXd* normal, Eigen::VectorXd* gradient) {
  const int count = 4 + static_cast<int>(tracks.size());
  normal->setZero(count, count);
  gradient->setZero(count);
  for (size_t k = 0; k < tracks.size(); ++k) {
    const EllipseParameters ellipse = shape.Ellipse(k);
    const std::array<int, 5> index = {0, 1, 2, 3, 4 + static_cast<int>(k)};
    for (const auto& point : *tracks[k]) {
      const Eigen::Matrix<double, 5, 1> d = SampsonJacobian(ellipse, point);
      // Chain rule: semi-axes (major, ratio * major).
      const std::array<double, 5> row = {d(0), d(1), d(3) * shape.majors[k], d(4),
                                         d(2) + shape.ratio * d(3)};
      const double residual = SampsonDistance(ellipse, point);
      for (int i = 0; i < 5; ++i) {
        (*gradient)(index[i]) += row[i] * residual;
        for (int j = 0; j < 5; ++j) (*normal)(index[i], index[j]) += row[i] * row[j];
      }
    }
  }
}

bool ApplyConcentricStep(const Concentric& shape, const Eigen::VectorXd& step, Concentric* moved) {
  *moved = shape;
  moved->centre += step.head<2>();
  moved->ratio += step(2);
  moved->angle += step(3);
  for (size_t k = 0; k < shape.majors.size(); ++k) moved->majors[k] += step(4 + k);
  if (!(moved->ratio > 0)) return false;
  for (double major : moved->majors) {
    if (!(major > 0)) return false;
  }
  return true;
}

// The start: the per-corner fits' shapes (axis tensors of unit determinant) combined by
// their element-wise median, each track's size from its points.
Concentric ConcentricStart(const std::vector<const EllipseFit*>& fits,
                           const std::vector<const std::vector<Eigen::Vector2d>*>& tracks,
                           const Eigen::Vector2d& centre) {
  std::vector<double> xx, xy, yy;
  for (const EllipseFit* fit : fits) {
    const Eigen::Rotation2Dd rotation(fit->angle_rad);
    const double a = fit->semi_axes_px.x(), b = fit->semi_axes_px.y();
    const Eigen::Matrix2d tensor = rotation.toRotationMatrix() *
                                   Eigen::Vector2d(b / a, a / b).asDiagonal() *
                                   rotation.toRotationMatrix().transpose();
    xx.push_back(tensor(0, 0));
    xy.push_back(tensor(0, 1));
    yy.push_back(tensor(1, 1));
  }
  Eigen::Matrix2d tensor;
  tensor << Median(xx), Median(xy), Median(xy), Median(yy);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(tensor);
  Concentric shape;
  shape.centre = centre;
  const Eigen::Vector2d eigenvalues = eigen.eigenvalues().cwiseMax(1e-12);
  shape.ratio = std::sqrt(eigenvalues(0) / eigenvalues(1));
  const Eigen::Vector2d major = eigen.eigenvectors().col(0);
  shape.angle = std::atan2(major.y(), major.x());
  const Eigen::Rotation2Dd rotation(shape.angle);
  for (const auto* track : tracks) {
    std::vector<double> majors;
    for (const auto& point : *track) {
      const Eigen::Vector2d local = rotation.inverse() * (point - centre);
      majors.push_back(std::hypot(local.x(), local.y() / shape.ratio));
    }
    shape.majors.push_back(std::max(Median(majors), 1e-6));
  }
  return shape;
}

ConcentricFit FitConcentric(const std::vector<const EllipseFit*>& fits,
                            const std::vector<const std::vector<Eigen::Vector2d>*>& tracks,
                            const Eigen::Vector2d& centre, int max_iterations) {
  ConcentricFit fit;
  Concentric shape = ConcentricStart(fits, tracks, centre);
  double cost = ConcentricCost(shape, tracks);
  double damping = kInitialDamping;
  Eigen::MatrixXd normal;
  Eigen::VectorXd gradient;
  Concentric moved;
  bool done = false;
  while (fit.iterations < max_iterations && !done) {
    ++fit.iterations;
    ConcentricNormal(shape, tracks, &normal, &gradient);
    const double size = *std::max_element(shape.majors.begin(), shape.majors.end());
    done = TryDampedStep(
               normal, gradient, &cost, &damping,
               [&](const Eigen::VectorXd& step) {
                 return step.head<2>().cwiseAbs().maxCoeff() <= 1e-12 * size &&
                        step.segment<2>(2).cwiseAbs().maxCoeff() <= 1e-12 &&
                        step.tail(shape.majors.size()).cwiseAbs().maxCoeff() <= 1e-12 * size;
               },
               [&](const Eigen::VectorXd& step) {
                 return ApplyConcentricStep(shape, step, &moved) ? ConcentricCost(moved, tracks)
                                                                 : std::numeric_limits<double>::infinity();
               },
               [&] { shape = moved; }) != DampedStep::kMoved;
  }
  // Covariance sigma^2 (J^T J)^+ (pseudo-inverse: circles leave the angle free).
  ConcentricNormal(shape, tracks, &normal, &gradient);
  size_t points = 0;
  for (const auto* track : tracks) points += track->size();
  const double redundancy = static_cast<double>(points) - static_cast<double>(normal.rows());
  const double sigma2 = redundancy > 0
                            ? std::max(cost / redundancy, kMinEllipseNoisePx * kMinEllipseNoisePx)
                            : std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd inverse =
      Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(normal).pseudoInverse();
  fit.centre_covariance_px2 = sigma2 * inverse.topLeftCorner<2, 2>();
  // Report the major axis as such.
  if (shape.ratio > 1) {
    for (double& major : shape.majors) major *= shape.ratio;
    shape.ratio = 1 / shape.ratio;
    shape.angle += std::numbers::pi / 2;
  }
  shape.angle = std::remainder(shape.angle, std::numbers::pi);
  fit.shape = std::move(shape);
  return fit;
}

}  // namespace

EllipseFit FitEllipseDirect(const std::vector<Eigen::Vector2d>& points_px) {
  EllipseFit fit;
  if (points_px.size() < 5) {
    fit.message = "too few points (" + std::to_string(points_px.size()) + " < 5)";
    return fit;
  }
  // Hartley normalisation: centroid at the origin, mean distance sqrt(2).
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& point : points_px) mean += point;
  mean /= static_cast<double>(points_px.size());
  double mean_distance = 0;
  for (const auto& point : points_px) mean_distance += (point - mean).norm();
  mean_distance /= static_cast<double>(points_px.size());
  if (!(mean_distance > 0)) {
    fit.message = "all points coincide";
    return fit;
  }
  const double scale = std::sqrt(2.0) / mean_distance;

  // Halir & Flusser: split the design matrix into quadratic (x^2, xy, y^2) and linear
  // (x, y, 1) parts and eliminate the linear part.
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(),
                  s3 = Eigen::Matrix3d::Zero();
  for (const auto& point : points_px) {
    const Eigen::Vector2d p = scale * (point - mean);
    const Eigen::Vector3d quadratic(p.x() * p.x(), p.x() * p.y(), p.y() * p.y());
    const Eigen::Vector3d linear(p.x(), p.y(), 1.0);
    s1 += quadratic * quadratic.transpose();
    s2 += quadratic * linear.transpose();
    s3 += linear * linear.transpose();
  }
  const Eigen::Vector3d s3_eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(s3).eigenvalues();
  if (!(s3_eigenvalues(0) > 1e-12 * s3_eigenvalues(2))) {
    fit.message = "points on a line";
    return fit;
  }
  const Eigen::Matrix3d t = -s3.ldlt().solve(s2.transpose());
  const Eigen::Matrix3d m = s1 + s2 * t;
  // Premultiplied by the inverse of the constraint matrix of 4ac - b^2 = 1.
  Eigen::Matrix3d reduced;
  reduced.row(0) = 0.5 * m.row(2);
  reduced.row(1) = -m.row(1);
  reduced.row(2) = 0.5 * m.row(0);
  const Eigen::EigenSolver<Eigen::Matrix3d> eigen(reduced);
  int best = -1;
  double best_eigenvalue = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const std::complex<double> eigenvalue = eigen.eigenvalues()(k);
    if (std::abs(eigenvalue.imag()) > 1e-12 * (1 + std::abs(eigenvalue.real()))) continue;
    const Eigen::Vector3d v = eigen.eigenvectors().col(k).real();
    const double constraint = (4 * v(0) * v(2) - v(1) * v(1)) / v.squaredNorm();
    // The ellipse is the eigenvector meeting the constraint; with exact points the
    // scatter is singular, so prefer the smallest eigenvalue among several.
    if (constraint > 1e-12 && std::abs(eigenvalue.real()) < best_eigenvalue) {
      best = k;
      best_eigenvalue = std::abs(eigenvalue.real());
    }
  }
  if (best < 0) {
    fit.message = "not an ellipse (the best conic is a hyperbola or parabola)";
    return fit;
  }
  const Eigen::Vector3d quadratic = eigen.eigenvectors().col(best).real();
  const Eigen::Vector3d linear = t * quadratic;

  // Conic A x^2 + B xy + C y^2 + D x + E y + F = 0 -> centre, axes, angle.
  Eigen::Matrix2d form;
  form << quadratic(0), 0.5 * quadratic(1), 0.5 * quadratic(1), quadratic(2);
  const Eigen::Vector2d centre = -0.5 * form.inverse() * linear.head<2>();
  const double at_centre = linear(2) + 0.5 * linear.head<2>().dot(centre);
  if (!(std::abs(at_centre) > 0)) {
    fit.message = "not a real ellipse";
    return fit;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(form / -at_centre);
  if (!(axes.eigenvalues()(0) > 0)) {
    fit.message = "not a real ellipse";
    return fit;
  }
  const Eigen::Vector2d major = axes.eigenvectors().col(0);
  fit.centre_px = mean + centre / scale;
  fit.semi_axes_px =
      Eigen::Vector2d(1 / std::sqrt(axes.eigenvalues()(0)), 1 / std::sqrt(axes.eigenvalues()(1))) /
      scale;
  fit.angle_rad = std::remainder(std::atan2(major.y(), major.x()), std::numbers::pi);
  if (!fit.centre_px.allFinite() || !fit.semi_axes_px.allFinite()) {
    fit.message = "not a real ellipse";
    return fit;
  }
  fit.rms_px = Rms(ParametersOf(fit), points_px);
  fit.found = true;
  return fit;
}

EllipseFit RefineEllipse(const std::vector<Eigen::Vector2d>& points_px, const EllipseFit& initial,
                         int max_iterations) {
  CADINSPECT_CHECK(initial.found) << "refining an ellipse that was not found";
  CADINSPECT_CHECK_GE(max_iterations, 0);
  EllipseParameters ellipse = ParametersOf(initial);
  double cost = SampsonCost(ellipse, points_px);
  double damping = kInitialDamping;
  Eigen::Matrix<double, 5, 5> normal;
  Eigen::Matrix<double, 5, 1> gradient;
  EllipseParameters candidate;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    EllipseNormal(ellipse, points_px, &normal, &gradient);
    const double size = 0.5 * (ellipse(2) + ellipse(3));
    const DampedStep outcome = TryDampedStep(
        normal, gradient, &cost, &damping,
        [&](const EllipseParameters& step) {
          return step.head<4>().cwiseAbs().maxCoeff() <= 1e-12 * size && std::abs(step(4)) <= 1e-12;
        },
        [&](const EllipseParameters& step) {
          candidate = ellipse + step;
          return candidate(2) > 0 && candidate(3) > 0 ? SampsonCost(candidate, points_px)
                                                      : std::numeric_limits<double>::infinity();
        },
        [&] { ellipse = candidate; });
    if (outcome != DampedStep::kMoved) break;
  }

  EllipseFit fit;
  if (!ellipse.allFinite()) {
    fit.message = "refinement diverged";
    return fit;
  }
  if (ellipse(2) < ellipse(3)) {
    std::swap(ellipse(2), ellipse(3));
    ellipse(4) += std::numbers::pi / 2;
  }
  ellipse(4) = std::remainder(ellipse(4), std::numbers::pi);
  fit.found = true;
  fit.centre_px = ellipse.head<2>();
  fit.semi_axes_px = ellipse.segment<2>(2);
  fit.angle_rad = ellipse(4);
  fit.rms_px = std::sqrt(cost / static_cast<double>(points_px.size()));
  // Covariance sigma^2 (J^T J)^+ (pseudo-inverse: a circle's angle is free).
  const int redundancy = static_cast<int>(points_px.size()) - 5;
  if (redundancy <= 0) {
    fit.centre_covariance_px2 =
        Eigen::Matrix2d::Identity() * std::numeric_limits<double>::infinity();
    return fit;
  }
  EllipseNormal(ellipse, points_px, &normal, &gradient);
  const double sigma2 = std::max(cost / redundancy, kMinEllipseNoisePx * kMinEllipseNoisePx);
  const Eigen::Matrix<double, 5, 5> inverse =
      Eigen::CompleteOrthogonalDecomposition<Eigen::Matrix<double, 5, 5>>(normal).pseudoInverse();
  fit.centre_covariance_px2 = sigma2 * inverse.topLeftCorner<2, 2>();
  return fit;
}

void TableCentreOptions::Check() const {
  if (min_points_per_corner < 5) {
    throw InputError("<options>", "min_points_per_corner", "expected >= 5 (5 points fix a conic)");
  }
  if (refine_iterations < 0) throw InputError("<options>", "refine_iterations", "expected >= 0");
  if (concentric_iterations < 0) {
    throw InputError("<options>", "concentric_iterations", "expected >= 0");
  }
  if (!(outlier_mads > 0 && std::isfinite(outlier_mads))) {
    throw InputError("<options>", "outlier_mads", "expected a finite value > 0");
  }
  if (!(min_spread_px >= 0 && std::isfinite(min_spread_px))) {
    throw InputError("<options>", "min_spread_px", "expected a finite value >= 0");
  }
}

TableCentreResult FitTableCentre(const std::vector<std::vector<Eigen::Vector2d>>& tracks,
                                 const TableCentreOptions& options) {
  options.Check();
  TableCentreResult result;
  result.fits.resize(tracks.size());
  std::vector<int> fitted;
  for (size_t i = 0; i < tracks.size(); ++i) {
    for (size_t j = 0; j < tracks[i].size(); ++j) {
      if (!tracks[i][j].allFinite()) {
        throw InputError(
            kTableCentre, Indexed("tracks", i),
            "expected finite pixel positions (point " + std::to_string(j) + " is not)");
      }
    }
    EllipseFit& fit = result.fits[i];
    if (static_cast<int>(tracks[i].size()) < options.min_points_per_corner) {
      fit.message = "too few points (" + std::to_string(tracks[i].size()) + " < " +
                    std::to_string(options.min_points_per_corner) + ")";
    } else {
      fit = FitEllipseDirect(tracks[i]);
      if (fit.found) fit = RefineEllipse(tracks[i], fit, options.refine_iterations);
    }
    if (fit.found) {
      fitted.push_back(static_cast<int>(i));
    } else {
      ++result.skipped_corners;
    }
  }
  if (fitted.empty()) {
    result.message = "no track is an ellipse (" + std::to_string(result.skipped_corners) + " of " +
                     std::to_string(tracks.size()) + " skipped)";
    return result;
  }

  // Robust rejection, first by the fits' rms (a track that is not one circle), then by
  // the centres' distance from their median.
  auto threshold = [&](const std::vector<double>& values) {
    const auto [median, spread] = MedianAndSpread(values);
    return median + options.outlier_mads * std::max(spread, options.min_spread_px);
  };
  std::vector<double> rms;
  for (int i : fitted) rms.push_back(result.fits[i].rms_px);
  const double rms_threshold = threshold(rms);
  std::vector<int> candidates;
  for (int i : fitted) {
    if (result.fits[i].rms_px <= rms_threshold) {
      candidates.push_back(i);
    } else {
      result.rejected_corners.push_back(i);
    }
  }
  std::vector<double> us, vs;
  for (int i : candidates) {
    us.push_back(result.fits[i].centre_px.x());
    vs.push_back(result.fits[i].centre_px.y());
  }
  const Eigen::Vector2d median_centre(Median(us), Median(vs));
  std::vector<double> distances;
  for (int i : candidates) distances.push_back((result.fits[i].centre_px - median_centre).norm());
  const double distance_threshold = threshold(distances);
  for (size_t k = 0; k < candidates.size(); ++k) {
    if (distances[k] <= distance_threshold) {
      result.inlier_corners.push_back(candidates[k]);
    } else {
      result.rejected_corners.push_back(candidates[k]);
    }
  }
  std::sort(result.rejected_corners.begin(), result.rejected_corners.end());

  // Information-weighted mean of the inlier centres; a plain mean when no fit has a
  // usable covariance (tracks of exactly 5 points).
  Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero(), plain = Eigen::Vector2d::Zero();
  for (int i : result.inlier_corners) {
    const EllipseFit& fit = result.fits[i];
    plain += fit.centre_px;
    if (!fit.centre_covariance_px2.allFinite()) continue;
    const Eigen::Matrix2d weight =
        fit.centre_covariance_px2.completeOrthogonalDecomposition().pseudoInverse();
    information += weight;
    weighted += weight * fit.centre_px;
  }
  plain /= static_cast<double>(result.inlier_corners.size());
  const Eigen::Vector2d information_eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(information).eigenvalues();
  if (information_eigenvalues(0) > 1e-12 * information_eigenvalues(1) &&
      information_eigenvalues(0) > 0) {
    result.mean_centre_px = information.ldlt().solve(weighted);
    result.centre_std_px = 1 / std::sqrt(information_eigenvalues(0));
  } else {
    result.mean_centre_px = plain;
    result.centre_std_px = std::numeric_limits<double>::infinity();
  }
  result.centre_px = result.mean_centre_px;
  std::vector<double> distances_from_mean;
  for (int i : result.inlier_corners) {
    distances_from_mean.push_back((result.fits[i].centre_px - result.mean_centre_px).norm());
  }
  result.spread_px = Median(distances_from_mean);
  result.found = true;
  result.message = std::to_string(result.inlier_corners.size()) + " corners combined, " +
                   std::to_string(result.rejected_corners.size()) + " rejected, " +
                   std::to_string(result.skipped_corners) + " skipped";

  if (options.concentric_refinement) {
    std::vector<const EllipseFit*> inlier_fits;
    std::vector<const std::vector<Eigen::Vector2d>*> inlier_tracks;
    for (int i : result.inlier_corners) {
      inlier_fits.push_back(&result.fits[i]);
      inlier_tracks.push_back(&tracks[i]);
    }
    const ConcentricFit concentric =
        FitConcentric(inlier_fits, inlier_tracks, result.centre_px, options.concentric_iterations);
    result.concentric_iterations = concentric.iterations;
    const Eigen::Vector2d covariance_eigenvalues =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(concentric.centre_covariance_px2)
            .eigenvalues();
    if (concentric.shape.centre.allFinite() && covariance_eigenvalues.allFinite()) {
      result.centre_px = concentric.shape.centre;
      result.centre_std_px = std::sqrt(std::max(0.0, covariance_eigenvalues(1)));
      result.minor_to_major = concentric.shape.ratio;
      result.major_angle_rad = concentric.shape.angle;
      result.message += ", refined as concentric ellipses";
    } else {
      result.message += "; the concentric refinement failed, kept the weighted mean";
    }
  }
  return result;
}

Eigen::Vector3d TableCentreOnPlane(const Camera& camera, const Rigid3& cam_from_table,
                                   const Eigen::Vector2d& centre_px) {
  CADINSPECT_CHECK(camera.valid()) << "camera not initialised";
  if (!centre_px.allFinite()) {
    throw InputError(kTableCentre, "centre_px", "expected a finite pixel");
  }
  const Ray3 ray_in_cam = camera.Unproject(centre_px);
  const Rigid3 table_from_cam = cam_from_table.Inverse();
  const Eigen::Vector3d origin_in_table = table_from_cam * ray_in_cam.origin;
  const Eigen::Vector3d direction_in_table = table_from_cam.Rotate(ray_in_cam.direction);
  if (!(std::abs(direction_in_table.z()) > 1e-9)) {
    throw InputError(kTableCentre, "cam_from_table",
                     "expected a table plane not seen edge-on (the ray runs along it)");
  }
  const double along = -origin_in_table.z() / direction_in_table.z();
  Eigen::Vector3d centre_in_table = origin_in_table + along * direction_in_table;
  centre_in_table.z() = 0;  // on the plane by construction; drop the round-off
  return centre_in_table;
}

}  // namespace cadinspect
