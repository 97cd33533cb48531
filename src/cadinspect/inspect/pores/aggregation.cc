#include "cadinspect/inspect/pores/aggregation.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void PoreLocationOptions::Check() const {
  if (ring_px < 1 || ring_px > 50) throw InputError("<options>", "ring_px", "expected 1..50 px");
}

void AggregationOptions::Check() const {
  if (tie != Tie::kClogged && tie != Tie::kOpen) throw InputError("<options>", "tie", "expected kClogged or kOpen");
  if (!(join_radius_mm > 0 && std::isfinite(join_radius_mm)))
    throw InputError("<options>", "join_radius_mm", "expected > 0 mm");
}

std::vector<ReferencePoreLocation> LocateReferencePores(const PoreExtractionResult& reference,
                                                        const RenderBuffers& buffers, const Camera& camera,
                                                        const Rigid3& cam_from_world,
                                                        const PoreOfTriangleFn& pore_of_triangle,
                                                        const PoreLocationOptions& options) {
  options.Check();
  CADINSPECT_CHECK(buffers.part_id.type() == CV_32SC1 && buffers.triangle_id.type() == CV_32SC1 &&
                   buffers.part_id.size() == buffers.triangle_id.size())
      << "part_id and triangle_id buffers needed";
  const bool with_depth = buffers.depth.type() == CV_32FC1 && buffers.depth.size() == buffers.part_id.size();
  const cv::Rect image(0, 0, buffers.part_id.cols, buffers.part_id.rows);
  const cv::Rect roi = reference.roi;
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  const int r = options.ring_px;
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
  std::vector<ReferencePoreLocation> out(reference.pores.size());
  std::map<int, int> votes;
  for (std::size_t k = 0; k < reference.pores.size(); ++k) {
    const ExtractedPore& pore = reference.pores[k];
    // Window: the blob's box grown by the ring, in image pixels; the blob mask from labels.
    const cv::Rect window = cv::Rect(pore.bbox.x - r, pore.bbox.y - r, pore.bbox.width + 2 * r, pore.bbox.height + 2 * r);
    cv::Mat blob = cv::Mat::zeros(window.size(), CV_8U);
    for (int y = pore.bbox.y; y < pore.bbox.y + pore.bbox.height; ++y)
      for (int x = pore.bbox.x; x < pore.bbox.x + pore.bbox.width; ++x)
        if (reference.labels.at<int>(y - roi.y, x - roi.x) == pore.label) blob.at<std::uint8_t>(y - window.y, x - window.x) = 1;
    cv::Mat grown;
    cv::dilate(blob, grown, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    votes.clear();
    ReferencePoreLocation& location = out[k];
    double depth_sum = 0;
    int depth_count = 0;
    for (int wy = 0; wy < window.height; ++wy)
      for (int wx = 0; wx < window.width; ++wx) {
        if (!grown.at<std::uint8_t>(wy, wx) || blob.at<std::uint8_t>(wy, wx)) continue;
        const cv::Point p(window.x + wx, window.y + wy);
        if (!image.contains(p)) continue;
        const int part = buffers.part_id.at<int>(p), triangle = buffers.triangle_id.at<int>(p);
        if (part < 0 || triangle < 0) continue;
        ++location.ring_pixels;
        const int id = pore_of_triangle(part, triangle);
        if (id >= 0) ++votes[id];
        if (with_depth) {
          const float d = buffers.depth.at<float>(p);
          if (d > 0) {
            depth_sum += d;
            ++depth_count;
          }
        }
      }
    for (const auto& [id, count] : votes)  // ascending id: ties go to the smaller
      if (count > location.votes) {
        location.votes = count;
        location.pore_id = id;
      }
    if (depth_count > 0) {
      const double depth = depth_sum / depth_count;
      const Ray3 ray = camera.Unproject(pore.centroid);
      if (std::abs(ray.direction.z()) > 1e-12) {
        const Eigen::Vector3d point_in_cam = ray.origin + ray.direction * ((depth - ray.origin.z()) / ray.direction.z());
        location.position_in_world = world_from_cam * point_in_cam;
        location.has_position = true;
      }
    }
  }
  return out;
}

namespace {

double Median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Votes, decision and area of a pore from its members.
void Decide(const std::vector<PoreObservation>& observations, const AggregationOptions& options, AggregatedPore* pore,
            int* ties) {
  pore->observations = static_cast<int>(pore->members.size());
  pore->clogged_votes = 0;
  std::vector<double> areas;
  for (int m : pore->members) {
    const PoreObservation& o = observations[static_cast<std::size_t>(m)];
    if (o.clogged) ++pore->clogged_votes;
    if (std::isfinite(o.measured_area_mm2)) areas.push_back(o.measured_area_mm2);
  }
  const int open_votes = pore->observations - pore->clogged_votes;
  pore->tie = pore->clogged_votes == open_votes;
  pore->clogged = pore->tie ? options.tie == AggregationOptions::Tie::kClogged : pore->clogged_votes > open_votes;
  if (pore->tie) ++*ties;
  pore->measured_area_mm2 = Median(std::move(areas));
  pore->position_in_world = observations[static_cast<std::size_t>(pore->members.front())].position_in_world;
}

std::int64_t CellKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  return (x * 73856093) ^ (y * 19349663) ^ (z * 83492791);
}

}  // namespace

AggregationResult AggregateByPoreId(const std::vector<PoreObservation>& observations, const AggregationOptions& options) {
  options.Check();
  AggregationResult result;
  result.observations = static_cast<int>(observations.size());
  std::map<int, std::vector<int>> by_id;
  for (std::size_t k = 0; k < observations.size(); ++k) {
    if (observations[k].pore_id < 0) {
      ++result.without_id;
      continue;
    }
    by_id[observations[k].pore_id].push_back(static_cast<int>(k));
  }
  for (auto& [id, members] : by_id) {
    AggregatedPore pore;
    pore.pore_id = id;
    pore.members = std::move(members);
    Decide(observations, options, &pore, &result.ties);
    result.pores.push_back(std::move(pore));
  }
  return result;
}

AggregationResult AggregateByDistance(const std::vector<PoreObservation>& observations, const AggregationOptions& options) {
  options.Check();
  AggregationResult result;
  result.observations = static_cast<int>(observations.size());
  const double radius = options.join_radius_mm;
  // Pores' first positions hashed into radius-sized cells (keys may collide: harmless,
  // every candidate's distance is checked).
  std::unordered_map<std::int64_t, std::vector<int>> cells;
  auto cell = [radius](double v) { return static_cast<std::int64_t>(std::floor(v / radius)); };
  std::vector<std::vector<int>> images_of;  // per pore: images of its members (sorted)
  for (std::size_t k = 0; k < observations.size(); ++k) {
    const PoreObservation& o = observations[k];
    const Eigen::Vector3d& p = o.position_in_world;
    CADINSPECT_CHECK(p.allFinite()) << "observation " << k << " has no finite position";
    const std::int64_t cx = cell(p.x()), cy = cell(p.y()), cz = cell(p.z());
    int best = -1;
    double best_distance = radius;
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const auto it = cells.find(CellKey(cx + dx, cy + dy, cz + dz));
          if (it == cells.end()) continue;
          for (int candidate : it->second) {
            const double distance = (result.pores[static_cast<std::size_t>(candidate)].position_in_world - p).norm();
            const auto& images = images_of[static_cast<std::size_t>(candidate)];
            if (std::binary_search(images.begin(), images.end(), o.image)) continue;
            if (distance < best_distance || (distance == best_distance && best >= 0 && candidate < best && distance < radius)) {
              best_distance = distance;
              best = candidate;
            }
          }
        }
    if (best < 0) {
      AggregatedPore pore;
      pore.position_in_world = p;
      pore.members.push_back(static_cast<int>(k));
      best = static_cast<int>(result.pores.size());
      result.pores.push_back(std::move(pore));
      images_of.push_back({o.image});
      cells[CellKey(cx, cy, cz)].push_back(best);
    } else {
      result.pores[static_cast<std::size_t>(best)].members.push_back(static_cast<int>(k));
      auto& images = images_of[static_cast<std::size_t>(best)];
      images.insert(std::upper_bound(images.begin(), images.end(), o.image), o.image);
    }
  }
  for (AggregatedPore& pore : result.pores) {
    std::map<int, int> ids;
    for (int m : pore.members)
      if (observations[static_cast<std::size_t>(m)].pore_id >= 0) ++ids[observations[static_cast<std::size_t>(m)].pore_id];
    int best_count = 0;
    for (const auto& [id, count] : ids)
      if (count > best_count) {
        best_count = count;
        pore.pore_id = id;
      }
    Decide(observations, options, &pore, &result.ties);
  }
  return result;
}

AggregationResult AggregateUnion(const std::vector<PoreObservation>& observations) {
  AggregationResult result;
  result.observations = static_cast<int>(observations.size());
  const AggregationOptions options;  // a single vote never ties
  for (std::size_t k = 0; k < observations.size(); ++k) {
    AggregatedPore pore;
    pore.pore_id = observations[k].pore_id;
    pore.members.push_back(static_cast<int>(k));
    Decide(observations, options, &pore, &result.ties);
    result.pores.push_back(std::move(pore));
  }
  return result;
}

}  // namespace cadinspect
