// Measuring an element's own pose on its own edgelets over all of its views together
// (issue 17): after each view's camera pose has been refined on the context, the
// element's rigid placement world_from_part is moved so that its projected edgelets fall
// on image edges of the right orientation in every view.
//
// Local fit: Gauss-Newton on the element's placement (a twist about the element's own
// centre, in the world frame), residual = distance along each projected normal to the
// nearest contrast-invariant edge pixel (compare/gradient_evidence) whose orientation
// agrees; Tukey's biweight with a scale from the median absolute deviation; the search
// narrows from `search_px` to `final_search_px`. Visibility (context in front, the
// element's own surface at the tested placement) is evaluated at each start and again
// after each fit.
//
// Bounded search: starts at the nominal placement and at turns about the element's
// three box axes (through its centre) by `start_turns_deg` both ways, each combined
// with shifts along its box axes by `start_shifts_mm`; every start is fitted, and
// the fit with the smallest number of false alarms (compare/gradient_evidence) wins.
// A part mounted on its other face is a turn of 180 degrees about a box axis.
//
// Uncertainty: sigma^2 H^-1 at the optimum, with sigma the robust residual scale and the
// counts of neighbouring edgelets scaled by the dependence length (they are not
// independent), as one-sigma translation (mm) and rotation (degrees).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/gradient_evidence.h"
#include "cadinspect/compare/view_edgelets.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct ElementPoseOptions {
  bool enabled = true;                    // measure element poses
  int iterations = 12;                    // Gauss-Newton iterations per start
  double search_px = 30;                  // search half length of the first iterations
  double final_search_px = 4;             // and of the last ones
  int wide_iterations = 6;                // iterations with the wide search
  double orientation_tolerance_deg = 25;  // gradient vs normal
  double min_scale_px = 0.7;              // floor of the robust scale
  int min_edgelets = 12;                  // fewer matched edgelets over all views: no fit from this start
  bool global_search = true;              // the starts below, not only the nominal one
  std::vector<double> start_turns_deg = {30, 90, 180};  // about each box axis, both ways (180 once)
  std::vector<double> start_shifts_mm = {10, 20};       // along each box axis, both ways
  double max_translation_mm = 40;         // fits that move the centre farther are dropped
  // A bounded fit (0: unbounded): the placement stays within this distance (mm) and
  // angle (degrees) of its start, the best fit within a tolerance.
  double bound_mm = 0;
  double bound_deg = 0;
  int max_edgelets_per_view = 400;        // thinned evenly to this many per view (speed)

  void Check() const;  // InputError("<options>", field, ...)
};

// One view of the element.
struct ElementPoseView {
  const Camera* camera = nullptr;
  Rigid3 cam_from_world;                   // refined on the context
  const GradientEvidence* evidence = nullptr;
  // The element's context in this view, its samples kept over the placements tried
  // (null: the search lines' rays are cast at each placement).
  const ContextSampler* context = nullptr;
};

// What the part's edgelets show at one placement, summed over the views.
struct PlacementSupport {
  int tested = 0;
  int supported = 0;
  double chance = 0;            // pooled chance level (tested-weighted)
  double log10_nfa = 0;
};

struct ElementPoseResult {
  bool measured = false;               // a fit was made
  Rigid3 world_from_part;              // measured placement (nominal when not measured)
  double offset_mm = 0;                // box-centre distance to the nominal placement
  double offset_deg = 0;               // angle of the relative rotation
  double symmetric_offset_mm = 0;      // mean distance of the measured edge points to the nominal ones (ADD-S)
  double sigma_mm = 0;                 // one-sigma translation uncertainty
  double sigma_deg = 0;                // one-sigma rotation uncertainty
  PlacementSupport nominal;            // support at the nominal placement (same scorer)
  PlacementSupport best;               // at the measured placement
  std::array<SupportCount, 8> best_octants{};  // there, per octant (SupportByOctant's counts; when measured)
  int starts = 0;                      // starts tried
  int best_start = -1;                 // which one won (0: nominal)
  double median_residual_px = 0;       // at the measured placement
  std::string stop_reason;
};

struct ElementPoseContext {
  const Raycaster* raycaster = nullptr;   // the nominal assembly
  int part = -1;                          // the element's index in it
  const EdgeletModel* model = nullptr;
  const Mesh* mesh = nullptr;
  Rigid3 nominal_world_from_part;
  ViewEdgeletOptions view_edgelets;
  FilterOptions filter;
  EvidenceOptions evidence;
  double tests = 1;                       // number of tests for the false alarms (elements x views)
  const PlacementSupport* nominal_support = nullptr;  // the support at the nominal placement, when the caller has it
};

ElementPoseResult MeasureElementPose(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                     const ElementPoseOptions& options);

// Support of the element's edgelets at a placement, over the views (the scorer of the
// search; visibility and parasitic filtering at that placement).
// octants (optional): SupportByOctant's counts at the same placement, from the same tests.
PlacementSupport SupportAtPlacement(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                    const Rigid3& world_from_part, std::array<SupportCount, 8>* octants = nullptr);

// Support of the element's edgelets at a placement per octant of its bounding box (the
// part-frame octant of each edgelet's point about the box centre), summed over the
// views: where on the element its outline is seen and where not. With `half_axis` 0..2,
// only the octants on `half_side` of that box axis are counted (the others stay empty;
// the same counts as the full call's for those octants, for half the rays).
std::array<SupportCount, 8> SupportByOctant(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                            const Rigid3& world_from_part, int half_axis = -1, int half_side = 0);

// Per-edgelet support pooled per octant of the element's box (the part-frame octant of
// each edgelet's point about `centre_in_part`: x above (1), y above (2), z above (4)),
// for the edgelets with use[i]; only the octants on `half_side` of `half_axis` when it
// is 0..2. Each octant's chance level is its own pooled one (PoolSupport).
std::array<SupportCount, 8> PoolByOctant(const std::vector<Edgelet>& edgelets, const std::vector<std::uint8_t>& use,
                                         const std::vector<EdgeletSupport>& each, const Eigen::Vector3f& centre_in_part,
                                         const EvidenceOptions& options, int half_axis = -1, int half_side = 0);

// Millimetres per pixel at a world point in the view that sees it finest (depth / fx;
// 1 / fx for a telecentric camera): a pixel's worth of motion there.
double FinestMmPerPixel(const std::vector<ElementPoseView>& views, const Eigen::Vector3d& point_in_world);

// The octants of one half of the box (bit `axis` of the octant index equal to `side`)
// pooled: counts add, the chance level is their tested-weighted mean.
SupportCount SupportOfHalf(const std::array<SupportCount, 8>& octants, int axis, int side);

// Counts pooled: tested and supported add, the chance level is the tested-weighted mean
// (1 when nothing was tested: nothing can be beyond it).
SupportCount PoolCounts(const std::vector<SupportCount>& counts);
// Per-view octant counts pooled over the views, octant by octant (PoolCounts).
std::array<SupportCount, 8> PoolOctantsOverViews(const std::vector<std::array<SupportCount, 8>>& views);

// The shape test (issue 17): one half of the element's outline moved on its own along
// the box axis that splits it. A part that is shorter or longer than the CAD's along an
// axis (a shorter leg, a lower flange, a shorter shaft) shows the outline of that half
// beside where the CAD has it, while the other half is in place. The shift, beyond
// `min_shift_mm` and up to `max_fraction` of the box's extent along the axis, comes
// from votes (the edge pixels of agreeing orientation along each considered edgelet's
// normal, converted to millimetres along the axis, in bins of the support distance);
// the `candidates` most voted shifts are counted at the shifted placement.
struct HalfShift {
  int axis = -1;       // box axis 0..2 (part frame)
  int side = 0;        // 1: the half above the box centre along it, 0: below
  double shift_mm = 0; // along the axis
  SupportCount here;   // the half at the placement
  SupportCount there;  // at the best shift (`here` when none was counted)
  int candidates = 0;  // shifts counted (for the false alarms)
  bool measured() const { return candidates > 0; }
};
HalfShift BestHalfShift(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                        const Rigid3& world_from_part, int axis, int side, double min_shift_mm, double max_fraction,
                        int candidates = 3);

// The edgelets that tell two placements apart, and their support: in each view, the
// considered edgelets of placement `a` with no considered edgelet of `b` within
// `distance_px` at an orientation within 30 degrees (`a_only`), and the reverse
// (`b_only`). Two placements that look alike (a symmetric part turned onto itself) have
// (almost) none.
struct PlacementContrast {
  SupportCount a_only;
  SupportCount b_only;
};
PlacementContrast ContrastPlacements(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                     const Rigid3& a_world_from_part, const Rigid3& b_world_from_part,
                                     double distance_px);

}  // namespace cadinspect
