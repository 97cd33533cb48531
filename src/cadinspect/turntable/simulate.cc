#include "cadinspect/turntable/simulate.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "cadinspect/io/image_io.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

std::string Numbered(const char* prefix, int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%s%03d.png", prefix, index);
  return name;
}

}  // namespace

void TurntableSimulationOptions::Check() const {
  station.Check();
  if (!(calibration_step_deg > 0 && calibration_step_deg <= 45)) {
    throw InputError("<options>", "calibration_step_deg", "expected 0 < step <= 45 degrees");
  }
  if (!(placement_mm >= 0 && placement_mm <= 10)) throw InputError("<options>", "placement_mm", "expected 0..10 mm");
  if (!(guess_error_mm >= 0 && guess_error_mm <= 50)) {
    throw InputError("<options>", "guess_error_mm", "expected 0..50 mm");
  }
  if (!(guess_error_deg >= 0 && guess_error_deg <= 90)) {
    throw InputError("<options>", "guess_error_deg", "expected 0..90 degrees");
  }
}

TurntableSequence SimulateTurntableSequence(const std::filesystem::path& folder, const std::string& part,
                                            const TurntableSimulationOptions& options) {
  options.Check();
  std::vector<TurntableDefect> defects = TurntableSampleDefects(part);
  Random random = Random::Stream(options.seed, 0x7AB1E);
  const double x = random.Uniform(-options.placement_mm, options.placement_mm);
  const double y = random.Uniform(-options.placement_mm, options.placement_mm);
  const double theta = random.Uniform(0.0, 360.0);
  const Rigid3 table_from_part = Rigid3::Translation(Eigen::Vector3d(x, y, 0)) * TurntableStation::TableRotation(theta);
  TurntableStationOptions station_options = options.station;
  station_options.seed = options.seed;
  auto mesh = std::make_shared<const Mesh>(MakeTurntablePart());
  const TurntableStation station(mesh, table_from_part, defects, station_options);

  PrepareOutputFolder(folder, false);
  std::filesystem::create_directories(folder / "calibration");
  std::filesystem::create_directories(folder / "frames");
  TurntableSequence sequence;
  sequence.folder = folder;
  sequence.name = part;
  sequence.part = mesh;
  sequence.mesh_path = folder / "part.stl";
  sequence.guess_x_mm = x + random.Uniform(-options.guess_error_mm, options.guess_error_mm);
  sequence.guess_y_mm = y + random.Uniform(-options.guess_error_mm, options.guess_error_mm);
  sequence.guess_theta_deg = theta + random.Uniform(-options.guess_error_deg, options.guess_error_deg);
  sequence.width = station_options.width;
  sequence.height = station_options.height;
  sequence.board = CheckerboardSpec{options.board.squares_x - 1, options.board.squares_y - 1, options.board.square_mm};
  const int board_images = std::max(1, static_cast<int>(std::lround(360.0 / options.calibration_step_deg)));
  for (int k = 0; k < board_images; ++k) {
    const double angle = k * options.calibration_step_deg;
    const std::filesystem::path path = folder / "calibration" / Numbered("b", k);
    WriteImage(path, station.BoardImage(options.board, angle));
    sequence.calibration.push_back({angle, path});
  }
  for (int k = 0; k < station.frame_count(); ++k) {
    const std::filesystem::path path = folder / "frames" / Numbered("f", k);
    WriteImage(path, station.Image(k));
    sequence.frames.push_back({station.AngleDeg(k), path});
  }
  WriteTurntableSequence(sequence);
  TurntableTruth truth;
  truth.fx = station.camera().fx();
  truth.cam_from_table = station.cam_from_table();
  station.camera().Project(station.cam_from_table() * Eigen::Vector3d::Zero(), &truth.centre_px);
  truth.table_from_part = table_from_part;
  truth.defects = defects;
  WriteTurntableTruth(folder, truth);
  return sequence;
}

}  // namespace cadinspect
