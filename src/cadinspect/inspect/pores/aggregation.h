// Result aggregation (paper 003 §4.4): the inspectable regions of successive images
// overlap, so a pore is inspected several times; its repeated results are joined and a
// majority vote decides.
//
// Joining by CAD pore id (ours): every reference pore is mapped back to the CAD pore it
// renders (LocateReferencePores: the rendered triangle ids in a ring of pixels just
// outside the reference blob, the screen's own cell around the hole, vote for the pore
// of their triangle, MeshScreenModel::PoreOfTriangle), so repeated inspections of a
// pore are joined exactly, whatever the pose errors.
//
// For comparison, the paper's distance-based joining (3D positions of observations from
// different images closer than a radius are the same pore) and "Union" (every
// observation is a result of its own, repeats are not removed).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <functional>
#include <limits>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/inspect/pores/pore_extraction.h"
#include "cadinspect/render/renderer.h"

namespace cadinspect {

struct MeshScreenModel;

// ---- CAD pore id of each reference pore ----

struct PoreLocationOptions {
  int ring_px = 2;  // width of the ring of pixels just outside the blob that votes
  void Check() const;
};

struct ReferencePoreLocation {
  int pore_id = -1;         // CAD pore id, -1 when no ring pixel names a pore
  int votes = 0;            // ring pixels naming pore_id
  int ring_pixels = 0;      // ring pixels on the screen (triangle id >= 0)
  bool has_position = false;
  Eigen::Vector3d position_in_world = Eigen::Vector3d::Zero();  // centroid's ray at the ring's mean depth
};

// The pore of a rendered (part, triangle), -1 for none: MeshScreenModel::PoreOfTriangle.
using PoreOfTriangleFn = std::function<int(int part, int triangle)>;

// reference: ExtractPores on the rendered reference; buffers: the same render's
// part_id, triangle_id and depth. Majority pore id of the ring; ties to the smaller id.
std::vector<ReferencePoreLocation> LocateReferencePores(const PoreExtractionResult& reference,
                                                        const RenderBuffers& buffers, const Camera& camera,
                                                        const Rigid3& cam_from_world,
                                                        const PoreOfTriangleFn& pore_of_triangle,
                                                        const PoreLocationOptions& options = {});
std::vector<ReferencePoreLocation> LocateReferencePores(const PoreExtractionResult& reference,
                                                        const RenderBuffers& buffers, const Camera& camera,
                                                        const Rigid3& cam_from_world, const MeshScreenModel& model,
                                                        const PoreLocationOptions& options = {});

// ---- Joining and voting ----

// One inspection of one reference pore in one image.
struct PoreObservation {
  int image = -1;    // which image (iteration)
  int pore_id = -1;  // CAD pore id (-1: unknown)
  Eigen::Vector3d position_in_world = Eigen::Vector3d::Zero();  // for distance-based joining
  bool clogged = false;
  double measured_area_mm2 = std::numeric_limits<double>::quiet_NaN();  // NaN when not measured
};

struct AggregationOptions {
  enum class Tie { kClogged, kOpen };
  Tie tie = Tie::kClogged;       // decision of a pore with as many clogged as open votes
  double join_radius_mm = 0.6;   // distance-based joining: closer than this is the same pore (a pore diameter)
  void Check() const;
};

struct AggregatedPore {
  int pore_id = -1;  // by id: the id; by distance: the most frequent id of the members (ties: smaller), -1 if none
  Eigen::Vector3d position_in_world = Eigen::Vector3d::Zero();  // the first member's
  int observations = 0;
  int clogged_votes = 0;
  bool tie = false;
  bool clogged = false;
  double measured_area_mm2 = std::numeric_limits<double>::quiet_NaN();  // median of the members' finite areas
  std::vector<int> members;  // observation indices, ascending
};

struct AggregationResult {
  std::vector<AggregatedPore> pores;
  int observations = 0;
  int without_id = 0;  // by id: observations with pore_id -1 (left out)
  int ties = 0;        // pores decided by the tie rule
};

// Joined by pore_id; pores in ascending id.
AggregationResult AggregateByPoreId(const std::vector<PoreObservation>& observations,
                                    const AggregationOptions& options = {});
// The paper's distance-based joining, in the given order of the observations: each joins
// the nearest existing pore (its first member's position) closer than join_radius_mm that
// has no member from the same image (ties: the earlier pore), else starts a new pore.
// Pores in order of their first member.
AggregationResult AggregateByDistance(const std::vector<PoreObservation>& observations,
                                      const AggregationOptions& options = {});
// "Union": every observation is its own result (repeats not removed), in the given order.
AggregationResult AggregateUnion(const std::vector<PoreObservation>& observations);

}  // namespace cadinspect
