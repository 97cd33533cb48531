// Reference rendering for pore inspection (issue 5: a 2104 x 1560 reference of a ~1M-facet
// mesh screen, target <= 0.1 s on 2 cores; the paper: 0.3 s on 24 workers). Sample A
// (sim/mesh_screens.h, ~1.1M triangles) seen by RoboCam's camera from 200 mm above its
// top screen. It times, median of N runs after warm-up:
//  - whole: one Render() (oneTBB over the rasteriser's tiles), part id + triangle id +
//    normal (what the pore inspection reads);
//  - backlit: RenderBacklit, the grey reference (part id + normal);
//  - greedy: 100 x 100 sub-images assigned by the paper's latency model (fitted on 400
//    training tiles of another view, timed one by one) with LPT, one thread per worker;
//  - stealing: the same sub-images under oneTBB work stealing.
// Usage: reference_render_bench [--runs N] [--warmup N] [--tile PX] [--workers N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#include "cadinspect/render/partitioned_render.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/pore_station.h"
#include "cadinspect/util/memory.h"

using namespace cadinspect;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double Time(int runs, int warmup, const F& f) {
  std::vector<double> times;
  for (int i = 0; i < warmup + runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (i >= warmup) times.push_back(s);
  }
  return Median(times);
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int runs = 5, warmup = 1, tile = 100, workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--runs")) runs = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--warmup")) warmup = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--tile")) tile = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--workers")) workers = std::atoi(argv[i + 1]);
  }
  const MeshScreenModel model = MakeMeshScreenModel(SampleAScreens());
  const Raycaster raycaster(model.assembly);
  const Camera camera = RoboCamCamera();
  const Rigid3 pose = Rigid3::LookAt({5, -8, 235.7}, {0, 0, 35.7}, {0, 1, 0});
  const Rigid3 training_pose = Rigid3::LookAt({60, 20, 190}, {45, 0, 20}, {0, 1, 0});
  RenderOptions options;
  options.depth = options.shaded = false;
  // Sub-images are ray cast: a rasterised sub-image still transforms every triangle of
  // the mesh, so its cost does not shrink with its size (measured: 17 ms per 100 x 100
  // tile, 9 s per image); a ray-cast one costs its pixels.
  RenderOptions tile_options = options;
  tile_options.method = RenderOptions::Method::kRayCast;
  RenderOptions raycast = options;
  raycast.method = RenderOptions::Method::kRayCast;
  std::printf("model=sample_a triangles=%zu pores=%zu image=%dx%d tile=%d workers=%d\n", model.TriangleCount(),
              model.pores.size(), camera.width(), camera.height(), tile, workers);

  // Offline: the latency model from 400 training tiles of another view.
  cv::Mat training_image;
  RenderBacklit(raycaster, camera, training_pose).convertTo(training_image, CV_8U, 255.0);
  const std::vector<cv::Rect> training_tiles = SplitImage({camera.width(), camera.height()}, tile);
  std::vector<SubImageFeatures> features;
  std::vector<double> seconds;
  for (std::size_t i = 0; i < training_tiles.size() && features.size() < 400; ++i) {
    features.push_back(ComputeSubImageFeatures(training_image(training_tiles[i])));
    seconds.push_back(Time(1, 0, [&] { RenderTile(raycaster, camera, training_pose, training_tiles[i], tile_options); }));
  }
  const RenderLatencyModel latency = RenderLatencyModel::Fit(features, seconds);
  double error = 0, total = 0;
  for (std::size_t i = 0; i < features.size(); ++i) {
    error += std::abs(latency.Predict(features[i]) - seconds[i]);
    total += seconds[i];
  }
  std::printf("latency_model training_tiles=%zu mean_tile_s=%.5f mean_abs_error_s=%.5f (%.0f%% of the mean)\n",
              features.size(), total / features.size(), error / features.size(), 100 * error / total);

  // Online: the capture decides the assignment.
  cv::Mat captured;
  RenderBacklit(raycaster, camera, pose).convertTo(captured, CV_8U, 255.0);
  const std::vector<cv::Rect> tiles = SplitImage({camera.width(), camera.height()}, tile);
  std::vector<double> predicted;
  const double predict_s = Time(runs, warmup, [&] {
    predicted.clear();
    for (const cv::Rect& r : tiles) predicted.push_back(latency.Predict(ComputeSubImageFeatures(captured(r))));
  });
  const auto assignment = GreedyAssign(predicted, workers);

  const double whole = Time(runs, warmup, [&] { Render(raycaster, camera, pose, options); });
  const double whole_raycast = Time(runs, warmup, [&] { Render(raycaster, camera, pose, raycast); });
  const double backlit = Time(runs, warmup, [&] { RenderBacklit(raycaster, camera, pose); });
  const double greedy = Time(runs, warmup, [&] { RenderAssigned(raycaster, camera, pose, tiles, assignment, tile_options); });
  const double stealing = Time(runs, warmup, [&] { RenderTilesStealing(raycaster, camera, pose, tiles, tile_options); });
  std::printf("whole_raster_s=%.4f whole_raycast_s=%.4f backlit_reference_s=%.4f greedy_tiles_raycast_s=%.4f (+ predict "
              "%.4f) stealing_tiles_raycast_s=%.4f\n",
              whole, whole_raycast, backlit, greedy, predict_s, stealing);
  return 0;
}
