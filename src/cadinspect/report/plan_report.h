// The inspection plan's HTML page (issue 4: "per element, the candidate sphere coloured
// by score with the chosen views marked; the path over the assembly; as images in the
// plan's HTML page").
//
// - DrawCandidateSphere: one element's candidate sphere, the unit directions from the
//   element's centre to its candidate eyes in an orthographic view from an oblique
//   direction. Accessible candidates are dots coloured by f_score (red, yellow, green
//   from 0 to the element's best), accessible candidates with too few edgelets left are
//   small grey dots, inaccessible ones dark red crosses; the chosen views that serve the
//   element are rings in PlanViewColour() with their id. The far hemisphere is drawn
//   faint (or not at all). A colour legend sits under the sphere.
// - DrawPlanPath: the assembly rendered shaded from an overview camera above and aside
//   it, far enough to see every chosen camera position; each chosen view a marker with
//   its id, a short line from it toward its target element, and the path in visiting
//   order (PlanResult::views are in path order) in PlanPathColour(), straight where the
//   leg is free and up-across-down where path.h would detour, closed when the path is.
// - PlanReportHtml / WritePlanReport: one self-contained page (images embedded as
//   base64 PNG data URIs, all text escaped): a summary, the path image, a table of
//   elements (one `<tr class="element">` per inspected element; class "element
//   not-inspectable" for one no view can inspect, with the reason), a table of views
//   (one `<tr class="view">` per chosen view) and per element its sphere image.
//
// Everything here is deterministic: the same plan gives the same images and page.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <filesystem>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/plan/path.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

// BGR colours of the drawings (public so that tests and readers can find them).
cv::Scalar PlanViewColour();  // chosen views: sphere rings, path markers, sight lines
cv::Scalar PlanPathColour();  // the path polyline
// The f_score ramp: t = f_score / best, clamped to 0..1: red (0), yellow (0.5), green (1).
cv::Scalar ScoreColour(double t);

struct PlanSphereOptions {
  int size_px = 360;                 // the image is size_px x size_px
  // The direction the sphere is seen from, about up_in_world: longitude from the
  // candidates' east axis (the world x axis for up = z) and elevation above the equator.
  double view_longitude_deg = -60;
  double view_elevation_deg = 35;
  Eigen::Vector3d up_in_world = Eigen::Vector3d::UnitZ();  // the candidates' pole (CandidateOptions::up_in_world)
  bool back_hemisphere = true;       // draw the far side faint (false: leave it out)

  void Check() const;  // InputError("<options>", field, ...)
};

struct PlanPathOptions {
  int width_px = 960, height_px = 720;  // the overview image
  double fov_deg = 50;                  // horizontal field of view of the overview camera
  // The overview direction about path.up_in_world, as PlanSphereOptions'.
  double view_longitude_deg = -60;
  double view_elevation_deg = 50;
  double margin = 0.08;  // fraction of each image side kept free of the fitted points
  // How the plan's path was made (PlanOptions::path): closed or not, and the detour
  // height and up axis of blocked legs. The plan does not record them.
  PathOptions path;

  void Check() const;
};

struct PlanReportOptions {
  std::string timestamp;  // shown in the title (the caller's clock); empty: none
  bool images = true;     // embed the path and sphere images (false: tables only)
  PlanSphereOptions sphere;
  PlanPathOptions path_image;

  void Check() const;
};

// The candidate sphere of plan.elements[element]; a size_px x size_px CV_8UC3 image.
// InternalError for an element index out of range.
cv::Mat DrawCandidateSphere(const PlanResult& plan, int element, const PlanSphereOptions& options = {});

// The overview camera and pose of DrawPlanPath: a pinhole camera looking at the
// assembly's centre (raycaster.world_bounds()) from the options' direction, as close
// as it can while the assembly's box, every chosen camera position and the path's
// detour points project inside the image's margin.
struct PlanOverview {
  Camera camera;
  Rigid3 cam_from_world;
};
PlanOverview PlanOverviewCamera(const Raycaster& raycaster, const PlanResult& plan, const PlanPathOptions& options = {});

// The path as drawn, in the world frame: the chosen camera positions in visiting order
// with the detour points of blocked legs between them, back to the first when closed.
std::vector<Eigen::Vector3d> PlanPathPoints(const Raycaster& raycaster, const PlanResult& plan,
                                            const PathOptions& options = {});

// The assembly alone, shaded (white background), from PlanOverviewCamera: what
// DrawPlanPath draws on. A width_px x height_px CV_8UC3 image.
cv::Mat RenderPlanOverview(const Raycaster& raycaster, const PlanResult& plan, const PlanPathOptions& options = {});

// The path over the assembly; a width_px x height_px CV_8UC3 image. `raycaster` is
// built from the planned assembly.
cv::Mat DrawPlanPath(const Raycaster& raycaster, const PlanResult& plan, const PlanPathOptions& options = {});

// The whole page.
std::string PlanReportHtml(const PlanResult& plan, const Assembly& assembly, const PlanReportOptions& options = {});

// Writes PlanReportHtml atomically to html. RuntimeError naming the file on failure.
void WritePlanReport(const std::filesystem::path& html, const PlanResult& plan, const Assembly& assembly,
                     const PlanReportOptions& options = {});

}  // namespace cadinspect
