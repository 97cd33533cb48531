#include "cadinspect/lens/lens_dataset.h"

#include <cstdio>

#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

std::string StripeName(int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "stripe_%02d.png", frame);
  return name;
}

Eigen::Vector3d ReadVector(const JsonNode& node) {
  const std::vector<double> v = node.AsDoubles(3);
  return {v[0], v[1], v[2]};
}

cv::Mat ReadMask(const std::filesystem::path& path, const LensSensor& sensor,
                 const std::string& json_file, const std::string& key) {
  return ReadGreyImage(path, sensor.width, sensor.height, json_file, key);
}

std::vector<SimulatedLensDefect> ReadTruth(const std::filesystem::path& path) {
  const JsonNode root = JsonNode::Load(path);
  root.ExpectFormat(kLensTruthFormat);
  const JsonNode list = root["defects"];
  std::vector<SimulatedLensDefect> defects;
  for (std::size_t i = 0; i < list.Size(); ++i) {
    const JsonNode d = list.At(i);
    SimulatedLensDefect defect;
    const std::string optics = d["optics"].AsString();
    if (optics == "transparent") {
      defect.optics = LensDefectOptics::kTransparent;
    } else if (optics == "opaque") {
      defect.optics = LensDefectOptics::kOpaque;
    } else {
      d["optics"].Fail("expected \"transparent\" or \"opaque\"");
    }
    const std::string kind = d["kind"].AsString();
    if (kind == "punctual") {
      defect.kind = LensDefectKind::kPunctual;
    } else if (kind == "linear") {
      defect.kind = LensDefectKind::kLinear;
    } else {
      d["kind"].Fail("expected \"punctual\" or \"linear\"");
    }
    defect.zone = LensZoneFromString(d["zone"].AsString(), root.file(), d["zone"].key());
    defect.centre_in_lens = ReadVector(d["centre_in_lens"]);
    defect.direction_in_lens = ReadVector(d["direction_in_lens"]);
    const std::vector<double> uv = d["uv"].AsDoubles(2);
    defect.uv = {uv[0], uv[1]};
    defect.size_mm = d["size_mm"].AsFiniteDouble();
    defect.width_mm = d["width_mm"].AsFiniteDouble();
    if (!(defect.size_mm > 0)) d["size_mm"].Fail("expected a size > 0 mm");
    if (!(defect.width_mm > 0)) d["width_mm"].Fail("expected a width > 0 mm");
    defects.push_back(defect);
  }
  return defects;
}

// Runs an options struct's Check, its InputError re-thrown naming the file and the key
// under `prefix` ("stripes.shift_px").
template <typename F>
void CheckAt(const std::filesystem::path& file, const std::string& prefix, F&& check) {
  try {
    check();
  } catch (const InputError& e) {
    throw InputError(file.string(), prefix + e.key(), e.expected());
  }
}

}  // namespace

Json LensDefectsToJson(const std::vector<SimulatedLensDefect>& defects) {
  Json list = Json::array();
  for (const SimulatedLensDefect& d : defects) {
    list.push_back({{"optics", ToString(d.optics)},
                    {"kind", ToString(d.kind)},
                    {"zone", ToString(d.zone)},
                    {"centre_in_lens", VectorToJson(d.centre_in_lens)},
                    {"direction_in_lens", VectorToJson(d.direction_in_lens)},
                    {"uv", Json::array({d.uv.x(), d.uv.y()})},
                    {"size_mm", d.size_mm},
                    {"width_mm", d.width_mm}});
  }
  return list;
}

void WriteLensDataset(const std::filesystem::path& folder, const LensSensor& sensor,
                      const StripeOptions& stripes, const std::vector<LensPoseSetup>& poses,
                      const std::vector<LensPoseImages>& images,
                      const std::vector<SimulatedLensDefect>* truth) {
  CADINSPECT_CHECK(poses.size() == images.size());
  PrepareOutputFolder(folder, /*overwrite=*/false);
  Json pose_list = Json::array();
  for (std::size_t p = 0; p < poses.size(); ++p) {
    char name[32];
    std::snprintf(name, sizeof(name), "pose_%02zu", p);
    const std::filesystem::path pose_folder = folder / name;
    std::filesystem::create_directories(pose_folder);
    const LensPoseSetup& setup = poses[p];
    WriteImage(pose_folder / "uniform.png", images[p].uniform);
    for (std::size_t n = 0; n < images[p].stripes.size(); ++n) {
      WriteImage(pose_folder / StripeName(static_cast<int>(n)), images[p].stripes[n]);
    }
    WriteImage(pose_folder / "roi.png", setup.roi);
    WriteImage(pose_folder / "owned.png", setup.owned);
    WriteImage(pose_folder / "zones.png", setup.zones);
    WriteNpy(pose_folder / "depth.npy", setup.depth_mm);
    const Viewpoint& v = setup.view.viewpoint;
    pose_list.push_back({{"folder", name},
                         {"cam_from_lens", PoseToJson(setup.view.cam_from_lens)},
                         {"viewpoint", Json::array({v.x, v.y, v.z, v.theta_z})},
                         {"aim_distance_mm", setup.view.aim_distance_mm}});
  }
  const Json root = {{"format", kLensDatasetFormat},
                     {"sensor",
                      {{"width", sensor.width},
                       {"height", sensor.height},
                       {"pixel_mm", sensor.pixel_mm},
                       {"focal_mm", sensor.focal_mm}}},
                     {"stripes",
                      {{"white_px", stripes.white_px},
                       {"period_px", stripes.period_px},
                       {"shift_px", stripes.shift_px}}},
                     {"poses", pose_list}};
  if (truth != nullptr) {
    WriteJsonFile(folder / "truth.json", Json{{"format", kLensTruthFormat}, {"defects", LensDefectsToJson(*truth)}});
  }
  WriteJsonFile(folder / "lens.json", root);  // last: a folder with lens.json is complete
}

LensDataset ReadLensDataset(const std::filesystem::path& folder) {
  const std::filesystem::path path = folder / "lens.json";
  if (!std::filesystem::exists(path)) {
    throw InputError(path.string(), "", "expected a lens dataset folder with lens.json (docs/LENS.md)");
  }
  const JsonNode root = JsonNode::Load(path);
  root.ExpectFormat(kLensDatasetFormat);
  LensDataset dataset;
  dataset.folder = folder;
  dataset.name = folder.filename().empty() ? folder.parent_path().filename().string()
                                           : folder.filename().string();
  const JsonNode sensor = root["sensor"];
  dataset.sensor.width = sensor["width"].AsInt();
  dataset.sensor.height = sensor["height"].AsInt();
  dataset.sensor.pixel_mm = sensor["pixel_mm"].AsFiniteDouble();
  dataset.sensor.focal_mm = sensor["focal_mm"].AsFiniteDouble();
  CheckAt(path, "sensor.", [&] { dataset.sensor.Check(); });
  const JsonNode stripes = root["stripes"];
  dataset.stripes.white_px = stripes["white_px"].AsInt();
  dataset.stripes.period_px = stripes["period_px"].AsInt();
  dataset.stripes.shift_px = stripes["shift_px"].AsInt();
  CheckAt(path, "stripes.", [&] { dataset.stripes.Check(); });
  const JsonNode poses = root["poses"];
  if (poses.Size() == 0) poses.Fail("expected at least one pose");
  for (std::size_t p = 0; p < poses.Size(); ++p) {
    const JsonNode pose = poses.At(p);
    const std::string name = pose["folder"].AsString();
    const std::filesystem::path pose_folder = ResolveInside(folder, name, path.string(), pose.key() + ".folder");
    LensPoseSetup setup;
    setup.index = static_cast<int>(p);
    setup.view.cam_from_lens = ParsePose(pose["cam_from_lens"]);
    const std::vector<double> v = pose["viewpoint"].AsDoubles(4);
    setup.view.viewpoint = {v[0], v[1], v[2], v[3]};
    setup.view.aim_distance_mm = pose["aim_distance_mm"].AsFiniteDouble();
    if (!(setup.view.aim_distance_mm > 0)) pose["aim_distance_mm"].Fail("expected a distance > 0 mm");
    setup.mm_per_px = dataset.sensor.MmPerPxAt(setup.view.aim_distance_mm);
    const std::string key = pose.key();
    setup.roi = ReadMask(pose_folder / "roi.png", dataset.sensor, path.string(), key + ".folder");
    setup.owned = ReadMask(pose_folder / "owned.png", dataset.sensor, path.string(), key + ".folder");
    setup.zones = ReadMask(pose_folder / "zones.png", dataset.sensor, path.string(), key + ".folder");
    double max_zone = 0;
    cv::minMaxLoc(setup.zones, nullptr, &max_zone);
    if (max_zone >= kLensZoneCount) {
      throw InputError((pose_folder / "zones.png").string(), "",
                       "expected zone values 0 (red), 1 (yellow) or 2 (green)");
    }
    setup.depth_mm = ReadNpy(pose_folder / "depth.npy");
    if (setup.depth_mm.type() != CV_32FC1 || setup.depth_mm.cols != dataset.sensor.width ||
        setup.depth_mm.rows != dataset.sensor.height) {
      throw InputError((pose_folder / "depth.npy").string(), "",
                       "expected a float32 array of the sensor's size (height x width)");
    }
    dataset.poses.push_back(std::move(setup));
    dataset.pose_folders.push_back(name);
  }
  if (std::filesystem::exists(folder / "truth.json")) dataset.truth = ReadTruth(folder / "truth.json");
  return dataset;
}

LensPoseImages ReadLensPoseImages(const LensDataset& dataset, int pose) {
  const std::filesystem::path pose_folder = dataset.folder / dataset.pose_folders.at(pose);
  const std::string json = (dataset.folder / "lens.json").string();
  const std::string key = "poses[" + std::to_string(pose) + "].folder";
  LensPoseImages images;
  images.uniform = ReadGreyImage(pose_folder / "uniform.png", dataset.sensor.width, dataset.sensor.height, json, key);
  for (int n = 0; n < dataset.stripes.Frames(); ++n) {
    images.stripes.push_back(ReadGreyImage(pose_folder / StripeName(n), dataset.sensor.width,
                                           dataset.sensor.height, json, key));
  }
  return images;
}

LensInspectionResult InspectLensDataset(const LensDataset& dataset, const LensGuideline& guideline,
                                        const LensInspectionOptions& options) {
  std::vector<LensPoseResult> poses;
  for (std::size_t p = 0; p < dataset.poses.size(); ++p) {
    const LensPoseImages images = ReadLensPoseImages(dataset, static_cast<int>(p));
    poses.push_back(InspectLensPose(dataset.poses[p], images, dataset.sensor, guideline, options));
  }
  return JudgeLens(std::move(poses), guideline);
}

}  // namespace cadinspect
