#include "cadinspect/turntable/sequence.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

constexpr const char* kSequenceFormat = "cadinspect.turntable/1";
constexpr const char* kTruthFormat = "cadinspect.turntable_truth/1";

std::vector<TurntableImage> ReadImages(const JsonNode& list, const std::filesystem::path& folder) {
  if (!list.IsArray()) list.Fail("expected an array of {\"angle_deg\", \"image\"}");
  std::vector<TurntableImage> images;
  for (std::size_t i = 0; i < list.Size(); ++i) {
    const JsonNode item = list.At(i);
    TurntableImage image;
    image.angle_deg = item["angle_deg"].AsFiniteDouble();
    image.image = ResolveInside(folder, item["image"].AsString(), list.file(), item["image"].key());
    images.push_back(image);
  }
  return images;
}

Json ImagesToJson(const std::vector<TurntableImage>& images, const std::filesystem::path& folder) {
  Json list = Json::array();
  for (const TurntableImage& image : images) {
    list.push_back({{"angle_deg", image.angle_deg},
                    {"image", std::filesystem::relative(image.image, folder).generic_string()}});
  }
  return list;
}

Eigen::Vector3d ToVector3(const JsonNode& node) {
  const std::vector<double> v = node.AsDoubles(3);
  return {v[0], v[1], v[2]};
}

Json FromVector(const Eigen::VectorXd& v) {
  Json list = Json::array();
  for (int i = 0; i < v.size(); ++i) list.push_back(v[i]);
  return list;
}

// The image header's size without decoding all of it is not offered by OpenCV; the first
// image of each list is read once to check it.
void CheckSize(const TurntableImage& image, int width, int height, const std::string& file, const std::string& key) {
  const cv::Mat read = cv::imread(image.image.string(), cv::IMREAD_UNCHANGED);
  if (read.empty()) throw InputError(image.image.string(), "", "expected a PNG or JPEG image that can be read");
  if (read.cols != width || read.rows != height) {
    throw InputError(file, key,
                     "expected images of " + std::to_string(width) + " x " + std::to_string(height) + " px (" +
                         image.image.filename().string() + " is " + std::to_string(read.cols) + " x " +
                         std::to_string(read.rows) + ")");
  }
}

}  // namespace

TurntableSequence ReadTurntableSequence(const std::filesystem::path& folder) {
  const std::filesystem::path file = folder / "turntable.json";
  if (!std::filesystem::is_regular_file(file)) {
    throw InputError(file.string(), "", "expected a turntable sequence's turntable.json (docs/TURNTABLE.md)");
  }
  const JsonNode root = JsonNode::Load(file);
  root.ExpectFormat(kSequenceFormat);
  TurntableSequence sequence;
  sequence.folder = folder;
  sequence.name = root.GetString("name", folder.filename().string());
  const JsonNode part = root["part"];
  sequence.mesh_path = ResolveInside(folder, part["mesh"].AsString(), file.string(), part["mesh"].key());
  sequence.part = ReadMesh(sequence.mesh_path);
  if (part.Has("table_from_rest")) sequence.table_from_rest = ParsePose(part["table_from_rest"]);
  if (const auto guess = root.Find("pose_guess")) {
    sequence.guess_x_mm = (*guess)["x_mm"].AsFiniteDouble();
    sequence.guess_y_mm = (*guess)["y_mm"].AsFiniteDouble();
    sequence.guess_theta_deg = (*guess)["theta_deg"].AsFiniteDouble();
  }
  sequence.width = root["width"].AsInt();
  sequence.height = root["height"].AsInt();
  if (sequence.width < 16 || sequence.height < 16) root["width"].Fail("expected an image size of at least 16 x 16 px");
  const JsonNode board = root["board"];
  sequence.board.inner_x = board["inner_x"].AsInt();
  sequence.board.inner_y = board["inner_y"].AsInt();
  sequence.board.square_mm = board["square_mm"].AsFiniteDouble();
  try {
    sequence.board.Check();
  } catch (const InputError& e) {
    throw InputError(file.string(), "board." + e.key(), e.expected());
  }
  sequence.calibration = ReadImages(root["calibration"], folder);
  sequence.frames = ReadImages(root["frames"], folder);
  if (sequence.frames.size() < 3) root["frames"].Fail("expected at least 3 part images over the turn");
  if (sequence.calibration.size() < 5) root["calibration"].Fail("expected at least 5 board images over the turn");
  CheckSize(sequence.calibration.front(), sequence.width, sequence.height, file.string(), "calibration[0].image");
  CheckSize(sequence.frames.front(), sequence.width, sequence.height, file.string(), "frames[0].image");
  return sequence;
}

std::optional<TurntableTruth> ReadTurntableTruth(const std::filesystem::path& folder) {
  const std::filesystem::path file = folder / "truth.json";
  if (!std::filesystem::exists(file)) return std::nullopt;
  const JsonNode root = JsonNode::Load(file);
  root.ExpectFormat(kTruthFormat);
  TurntableTruth truth;
  truth.fx = root["fx"].AsFiniteDouble();
  truth.cam_from_table = ParsePose(root["cam_from_table"]);
  const std::vector<double> centre = root["centre_px"].AsDoubles(2);
  truth.centre_px = {centre[0], centre[1]};
  truth.table_from_part = ParsePose(root["table_from_part"]);
  const JsonNode defects = root["defects"];
  for (std::size_t i = 0; i < defects.Size(); ++i) {
    const JsonNode d = defects.At(i);
    TurntableDefect defect;
    const std::string kind = d["kind"].AsString();
    if (kind == "scratch") defect.kind = TurntableDefect::Kind::kScratch;
    else if (kind == "dent") defect.kind = TurntableDefect::Kind::kDent;
    else d["kind"].Fail("expected \"scratch\" or \"dent\"");
    defect.name = d["name"].AsString();
    defect.face_normal = ToVector3(d["face_normal"]);
    defect.start = ToVector3(d["start"]);
    defect.end = ToVector3(d["end"]);
    defect.width_mm = d["width_mm"].AsFiniteDouble();
    defect.slope_deg = d["slope_deg"].AsFiniteDouble();
    defect.min_slope_deg = d.GetDouble("min_slope_deg", 0.0);
    if (!(defect.width_mm > 0) || defect.face_normal.norm() < 0.5) d.Fail("expected a defect with width_mm > 0 and a unit face_normal");
    truth.defects.push_back(defect);
  }
  return truth;
}

void WriteTurntableSequence(const TurntableSequence& sequence) {
  const std::filesystem::path& folder = sequence.folder;
  WriteStlBinary(*sequence.part, folder / "part.stl");
  Json root = {{"format", kSequenceFormat},
               {"name", sequence.name},
               {"part", {{"mesh", "part.stl"}, {"table_from_rest", PoseToJson(sequence.table_from_rest)}}},
               {"pose_guess",
                {{"x_mm", sequence.guess_x_mm}, {"y_mm", sequence.guess_y_mm}, {"theta_deg", sequence.guess_theta_deg}}},
               {"width", sequence.width},
               {"height", sequence.height},
               {"board",
                {{"inner_x", sequence.board.inner_x},
                 {"inner_y", sequence.board.inner_y},
                 {"square_mm", sequence.board.square_mm}}},
               {"calibration", ImagesToJson(sequence.calibration, folder)},
               {"frames", ImagesToJson(sequence.frames, folder)}};
  WriteJsonFile(folder / "turntable.json", root);
}

void WriteTurntableTruth(const std::filesystem::path& folder, const TurntableTruth& truth) {
  Json defects = Json::array();
  for (const TurntableDefect& d : truth.defects) {
    defects.push_back({{"name", d.name},
                       {"kind", ToString(d.kind)},
                       {"face_normal", FromVector(d.face_normal)},
                       {"start", FromVector(d.start)},
                       {"end", FromVector(d.end)},
                       {"width_mm", d.width_mm},
                       {"slope_deg", d.slope_deg},
                       {"min_slope_deg", d.min_slope_deg},
                       {"area_mm2", d.AreaMm2()}});
  }
  const Json root = {{"format", kTruthFormat},
                     {"fx", truth.fx},
                     {"cam_from_table", PoseToJson(truth.cam_from_table)},
                     {"centre_px", {truth.centre_px.x(), truth.centre_px.y()}},
                     {"table_from_part", PoseToJson(truth.table_from_part)},
                     {"defects", defects}};
  WriteJsonFile(folder / "truth.json", root);
}

}  // namespace cadinspect
