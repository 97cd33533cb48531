// A recorded lens inspection (issue 8): what a real station, or the simulator, hands to
// the inspection, one folder per lens.
//
// lens.json ("cadinspect.lens_dataset/1"):
//   {"format": "cadinspect.lens_dataset/1",
//    "sensor": {"width": 1034, "height": 778, "pixel_mm": 0.00465, "focal_mm": 25},
//    "stripes": {"white_px": 6, "period_px": 18, "shift_px": 1},
//    "poses": [{"folder": "pose_00", "cam_from_lens": [16 numbers],
//               "viewpoint": [x, y, z, theta_z], "aim_distance_mm": 512.3}, ...]}
// Per pose folder: uniform.png (the uniform back-light), stripe_00.png ...
// stripe_{N-1}.png (N = period / shift frames, eq. 9-10), and the pose's masks made by
// planning from the CAD: roi.png (non-zero: inspected), owned.png (non-zero: this pose
// owns the element there), zones.png (0 red, 1 yellow, 2 green), depth.npy (float32
// depth in mm along the optical axis, 0 off the lens). All images have the sensor's size.
// truth.json (optional, "cadinspect.lens_truth/1"): the simulated defects, for scoring:
//   {"defects": [{"optics": "transparent", "kind": "punctual", "zone": "red",
//                 "centre_in_lens": [x, y, z], "direction_in_lens": [x, y, z],
//                 "size_mm": 1.4, "width_mm": 0.3, "uv": [u, v]}, ...]}
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/inspect/lens/aspect_image.h"
#include "cadinspect/lens/lens_inspection.h"
#include "cadinspect/lens/station.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kLensDatasetFormat = "cadinspect.lens_dataset/1";
inline constexpr const char* kLensTruthFormat = "cadinspect.lens_truth/1";

struct LensDataset {
  std::filesystem::path folder;
  std::string name;             // the folder's name
  LensSensor sensor;
  StripeOptions stripes;
  std::vector<LensPoseSetup> poses;
  std::vector<std::string> pose_folders;
  std::optional<std::vector<SimulatedLensDefect>> truth;
};

// Writes lens.json, the pose folders and, when truth is given, truth.json. The folder
// must not exist or be empty.
void WriteLensDataset(const std::filesystem::path& folder, const LensSensor& sensor,
                      const StripeOptions& stripes, const std::vector<LensPoseSetup>& poses,
                      const std::vector<LensPoseImages>& images,
                      const std::vector<SimulatedLensDefect>* truth);

// Reads lens.json, the masks and truth.json; InputError naming the file and key.
LensDataset ReadLensDataset(const std::filesystem::path& folder);
// The pose's images; InputError naming a missing or mis-sized image.
LensPoseImages ReadLensPoseImages(const LensDataset& dataset, int pose);

// Inspects every pose of a dataset and judges the lens.
LensInspectionResult InspectLensDataset(const LensDataset& dataset, const LensGuideline& guideline,
                                        const LensInspectionOptions& options = {});

Json LensDefectsToJson(const std::vector<SimulatedLensDefect>& defects);

}  // namespace cadinspect
