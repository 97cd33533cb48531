// Pore size measurement (paper 003 §5.4): a captured pore's pixel area converted to mm²
// with a conversion taken from the CAD for each image, so that it follows the camera's
// distance and tilt as the robot moves, without a ruler.
//
// The rule. The reference is rendered from the CAD at the captured image's estimated
// pose, and each reference pore is a CAD pore with a designed area (mm²). For a matched
// pair (reference pore r, captured pore c):
//   kPerPore  (default): factor_r = designed_area_mm2(r) / area_px(r), the mm² that one
//             pixel covers at that very pore (perspective and the tilt of the screen at
//             r included); measured(c) = area_px(c) * factor_r.
//   kPerImage: one factor for the image, sum of designed areas / sum of reference pixel
//             areas over all reference pores with a designed area (the paper's "area of
//             the inspectable region in the CAD against its pixel size"); measured(c) =
//             area_px(c) * factor.
// A captured pore as large as its reference therefore measures the designed area; one
// grown or shrunk by printing measures proportionally more or less. Seen obliquely, the
// backlight shows through a pore of a sheet of thickness t less a strip about
// diameter * t * tan(angle) wide that its wall hides: the factor absorbs it exactly for
// a pore of the designed size, and leaves a small bias for a pore printed larger or
// smaller (the strip grows with the diameter only). On a rendered flat screen at 10°,
// 20 px/mm, 0.6 mm sheet (pores_rendered_test.cc): pores of the designed 0.283 mm²
// measure 0.2826 mm² on average, each within 2.3 %; pores printed at 0.33 mm² measure
// 0.337 mm² (+2.2 %), each within 9 %.
#pragma once

#include <vector>

#include "cadinspect/inspect/pores/pore_extraction.h"
#include "cadinspect/inspect/pores/pore_matching.h"

namespace cadinspect {

struct PoreAreaOptions {
  enum class Conversion { kPerPore, kPerImage };
  Conversion conversion = Conversion::kPerPore;
  void Check() const;
};

struct PoreAreaMeasurement {
  int designed = -1;  // reference pore index
  int captured = -1;  // captured pore index
  double designed_area_mm2 = 0;
  double reference_area_px = 0;
  double captured_area_px = 0;
  double mm2_per_px = 0;  // the conversion used
  double measured_area_mm2 = 0;
};

struct PoreAreaResult {
  std::vector<PoreAreaMeasurement> pores;  // one per match with a designed area, in match order
  double image_mm2_per_px = 0;             // the kPerImage factor (computed for both rules; 0 when none)
  int without_design = 0;                  // matches whose reference pore has no designed area (<= 0)
};

// designed_area_mm2: per reference pore (the CAD pore's designed area; <= 0 or NaN
// when unknown, e.g. the pore id was not found).
PoreAreaResult MeasurePoreAreas(const std::vector<ExtractedPore>& reference, const std::vector<double>& designed_area_mm2,
                                const std::vector<ExtractedPore>& captured, const PoreMatchingResult& matching,
                                const PoreAreaOptions& options = {});

}  // namespace cadinspect
