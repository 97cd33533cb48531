#include "cadinspect/inspect/pores/pore_area.h"

#include <cmath>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void PoreAreaOptions::Check() const {
  if (conversion != Conversion::kPerPore && conversion != Conversion::kPerImage)
    throw InputError("<options>", "conversion", "expected kPerPore or kPerImage");
}

PoreAreaResult MeasurePoreAreas(const std::vector<ExtractedPore>& reference, const std::vector<double>& designed_area_mm2,
                                const std::vector<ExtractedPore>& captured, const PoreMatchingResult& matching,
                                const PoreAreaOptions& options) {
  options.Check();
  CADINSPECT_CHECK(designed_area_mm2.size() == reference.size()) << "one designed area per reference pore";
  auto known = [&](int r) {
    const double a = designed_area_mm2[static_cast<std::size_t>(r)];
    return std::isfinite(a) && a > 0 && reference[static_cast<std::size_t>(r)].area_px > 0;
  };
  PoreAreaResult result;
  double sum_mm2 = 0, sum_px = 0;
  for (std::size_t r = 0; r < reference.size(); ++r)
    if (known(static_cast<int>(r))) {
      sum_mm2 += designed_area_mm2[r];
      sum_px += reference[r].area_px;
    }
  result.image_mm2_per_px = sum_px > 0 ? sum_mm2 / sum_px : 0;
  for (const PoreMatch& match : matching.matches) {
    CADINSPECT_CHECK(match.designed >= 0 && match.designed < static_cast<int>(reference.size()) && match.captured >= 0 &&
                     match.captured < static_cast<int>(captured.size()))
        << "match out of range";
    if (!known(match.designed)) {
      ++result.without_design;
      continue;
    }
    PoreAreaMeasurement m;
    m.designed = match.designed;
    m.captured = match.captured;
    m.designed_area_mm2 = designed_area_mm2[static_cast<std::size_t>(match.designed)];
    m.reference_area_px = reference[static_cast<std::size_t>(match.designed)].area_px;
    m.captured_area_px = captured[static_cast<std::size_t>(match.captured)].area_px;
    m.mm2_per_px = options.conversion == PoreAreaOptions::Conversion::kPerPore ? m.designed_area_mm2 / m.reference_area_px
                                                                               : result.image_mm2_per_px;
    m.measured_area_mm2 = m.captured_area_px * m.mm2_per_px;
    result.pores.push_back(m);
  }
  return result;
}

}  // namespace cadinspect
