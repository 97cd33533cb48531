// Projecting edgelets into a view, filtering them (paper 000 §4.4.1, §4.4.4) and matching
// them to image edges along their normals (§4.3-4.4).
//
// Filtering: an edgelet hidden by any surface (another part or the element itself) is
// not considered; an edgelet whose search line crosses an edge of the context (the
// assembly without the element: a change of part, a depth jump or a crease) is
// parasitic and not considered, since an image edge found there could come from the
// context. The context is evaluated with sparse rays along the search lines
// (FilterEdgelets); FilterEdgeletsDense does the same on whole rendered images and
// gives the same answer (tested).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/compare/context_sampler.h"
#include "cadinspect/compare/image_edges.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"

namespace cadinspect {

struct MatchOptions {
  double search_half_length_px = 12.0;  // search line half length along each normal
  double max_orientation_deg = 20.0;    // θ_th: gradient vs search line
  double weight_sigma_px = 3.0;         // a match at distance d weighs exp(-d^2 / (2 sigma^2))

  void Check() const;
};

struct FilterOptions {
  double visibility_tolerance_mm = 0.5;     // a surface this close in front of an edgelet does not hide it ...
  double visibility_tolerance_rel = 0.003;  // ... nor one within this fraction of its distance
  double depth_jump_rel = 0.01;             // context depth jump between neighbouring pixels (fraction of depth) that is an edge
  double crease_deg = 40.0;                 // context normal change that is an edge
  double image_margin_px = 2.0;             // edgelets closer than this to the border are outside

  void Check() const;
};

struct ProjectedEdgelet {
  Eigen::Vector2d pixel;            // projection of the edgelet's point
  Eigen::Vector2d normal;           // unit image normal of the projected edge
  Eigen::Vector3d point_in_world;
  bool in_image = false;            // projects inside the image (margin) in front of the camera
};

enum class EdgeletStatus : std::uint8_t { kOutside, kHidden, kParasitic, kConsidered };

struct EdgeMatch {
  bool found = false;
  double offset_px = 0.0;  // signed distance along the normal to the matched edge (sub-pixel)
  double weight = 0.0;     // Gaussian of the distance; 0 when not found
};

// The visibility ray to a world point: from the camera centre (pinhole) or from behind
// the scene along the axis (telecentric), unit direction; *distance gets the point's
// distance along it.
Ray3 RayToPoint(const Camera& camera, const Rigid3& world_from_cam, const Raycaster& raycaster,
                const Eigen::Vector3d& point_in_world, double* distance);
// The ray through a pixel centre, in the world; a telecentric ray starts behind the scene.
Ray3 PixelRay(const Camera& camera, const Rigid3& world_from_cam, const Raycaster& raycaster,
              const Eigen::Vector2i& pixel);
// A surface hit nearer than this along that ray hides the point (the tolerances).
double VisibilityLimit(double distance, const FilterOptions& options);

// Projects part-frame edgelets of a part placed by world_from_part.
std::vector<ProjectedEdgelet> ProjectEdgelets(const std::vector<Edgelet>& edgelets, const Rigid3& world_from_part,
                                              const Camera& camera, const Rigid3& cam_from_world,
                                              const FilterOptions& options);

// Visibility and parasitic filtering with sparse rays. element: the part index of the
// edgelets' part. search_half_length_px: the matching's.
// `context`: the element's context in this view, whose samples are kept (null: cast).
std::vector<EdgeletStatus> FilterEdgelets(const Raycaster& raycaster, const Camera& camera,
                                          const Rigid3& cam_from_world, int element,
                                          const std::vector<ProjectedEdgelet>& edgelets,
                                          double search_half_length_px, const FilterOptions& options,
                                          const ContextSampler* context = nullptr);

// The same for the element placed elsewhere than in the raycaster's assembly (a pose
// search): `moved_from_nominal` maps the element's nominal placement to the tested one
// (world frame; identity gives FilterEdgelets' answer). The element's own surface hides
// an edgelet through rays mapped back to its nominal placement; the context through
// rays that pass through the element. `context`: the element's context in this view
// (its samples kept over many placements), or null to cast the search lines' rays.
std::vector<EdgeletStatus> FilterEdgeletsAtPose(const Raycaster& raycaster, const Camera& camera,
                                                const Rigid3& cam_from_world, int element,
                                                const Rigid3& moved_from_nominal,
                                                const std::vector<ProjectedEdgelet>& edgelets,
                                                double search_half_length_px, const FilterOptions& options,
                                                const ContextSampler* context = nullptr);

// The same from dense renders: `full` (the whole assembly, depth) for visibility is
// replaced by the same sparse visibility rays, and `context` (the assembly without the
// element: depth, part id, normal) is read along the search lines.
std::vector<EdgeletStatus> FilterEdgeletsDense(const Raycaster& raycaster, const Camera& camera,
                                               const Rigid3& cam_from_world, int element,
                                               const std::vector<ProjectedEdgelet>& edgelets,
                                               const RenderBuffers& context, double search_half_length_px,
                                               const FilterOptions& options);

// The nearest edge pixel along the normal (both ways) whose gradient is within θ_th of
// the search line.
EdgeMatch MatchAlongNormal(const ImageEdges& edges, const ProjectedEdgelet& edgelet, const MatchOptions& options);

// The image gradient at a sub-pixel position (bilinear).
Eigen::Vector2d SampleGradient(const ImageEdges& edges, double x, double y);

// The pixel centres of a search line: round(pixel + k * normal), k = -L..L.
void SearchLinePixels(const ProjectedEdgelet& edgelet, double half_length_px, int width, int height,
                      std::vector<Eigen::Vector2i>* pixels);

}  // namespace cadinspect
