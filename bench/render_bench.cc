// render_bench: times Render (depth + part id + normal) of a procedural ~1M-triangle
// wavy height field filling a 2104x1560 pinhole view; median of --runs after
// --warmup renders, on all cores unless --threads says otherwise. The default Render
// (RenderOptions::Method::kAuto: the tiled rasteriser for this undistorted camera) is
// timed; --raycast times the Embree ray caster (kRayCast) instead, and --compare
// renders once with both and prints how many pixels agree.
//
// --dump-rays FILE writes the exact float32 rays Render casts as FILE (.npy, N x 6:
// origin, direction in the world frame), and beside it FILE's stem + ".vertices.npy"
// (V x 3 float32, world frame), ".triangles.npy" (T x 3 uint32) and ".t_hit.npy" (N
// float32: our hit distance in units of the ray direction, inf for none, from the
// timed method's buffers), for bench/open3d_raycast.py.
#include <tbb/info.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/parallel.h"
#include "cadinspect/util/memory.h"

namespace {

using Clock = std::chrono::steady_clock;

double CpuSeconds() {
  timespec now;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return now.tv_sec + 1e-9 * now.tv_nsec;
}

double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// A height field z = f(x, y) over width x depth mm with nx x ny vertices.
cadinspect::Mesh WavyHeightField(int nx, int ny, double width, double depth) {
  std::vector<Eigen::Vector3f> vertices;
  vertices.reserve(static_cast<std::size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = -width / 2 + width * i / (nx - 1);
      const double y = -depth / 2 + depth * j / (ny - 1);
      const double z = 3.0 * std::sin(x / 7.0) * std::cos(y / 9.0) + 1.5 * std::sin((x + y) / 4.0) +
                       0.4 * std::sin(x * 1.3) * std::sin(y * 1.1);
      vertices.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    }
  }
  std::vector<cadinspect::Triangle> triangles;
  triangles.reserve(static_cast<std::size_t>(nx - 1) * (ny - 1) * 2);
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const auto a = static_cast<std::uint32_t>(j * nx + i), b = a + 1,
                 c = static_cast<std::uint32_t>((j + 1) * nx + i), d = c + 1;
      triangles.push_back({a, b, d});  // counter-clockwise seen from +z
      triangles.push_back({a, d, c});
    }
  }
  return cadinspect::Mesh::FromIndexed(std::move(vertices), std::move(triangles), "height field");
}

void WriteNpy(const std::filesystem::path& path, const char* descr, const void* data,
              std::size_t bytes, const std::vector<std::size_t>& shape) {
  std::string shape_text = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    shape_text += std::to_string(shape[i]) + (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
  }
  shape_text += ")";
  std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': " +
                       shape_text + ", }";
  const std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY\x01\x00", 8);
  const auto length = static_cast<std::uint16_t>(header.size());
  out.put(static_cast<char>(length & 0xFF));
  out.put(static_cast<char>(length >> 8));
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
  if (!out) {
    std::cerr << "cannot write " << path << "\n";
    std::exit(1);
  }
}

std::filesystem::path Sibling(const std::filesystem::path& file, const std::string& suffix) {
  return file.parent_path() / (file.stem().string() + suffix);
}

}  // namespace

int main(int argc, char** argv) {
  cadinspect::KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int runs = 15, warmup = 3, threads = 0, grid_x = 820, grid_y = 610, tile = 16;
  int raster_tile = 64;
  bool streams = false, robust = true, part_id_only = false, raycast = false, compare = false;
  std::string quality = "high", dump_rays;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--runs") runs = std::stoi(next());
    else if (arg == "--warmup") warmup = std::stoi(next());
    else if (arg == "--threads") threads = std::stoi(next());
    else if (arg == "--grid") { grid_x = std::stoi(next()); grid_y = grid_x * 3 / 4; }
    else if (arg == "--tile") tile = std::stoi(next());
    else if (arg == "--streams") streams = true;
    else if (arg == "--raycast") raycast = true;
    else if (arg == "--compare") compare = true;
    else if (arg == "--raster-tile") raster_tile = std::stoi(next());
    else if (arg == "--part-id-only") part_id_only = true;
    else if (arg == "--no-robust") robust = false;
    else if (arg == "--quality") quality = next();
    else if (arg == "--dump-rays") dump_rays = next();
    else {
      std::cerr << "usage: render_bench [--runs N] [--warmup N] [--threads N] [--grid N] "
                   "[--tile N] [--raster-tile N] [--raycast] [--compare] [--streams] [--part-id-only] [--no-robust] [--quality low|medium|high] [--dump-rays FILE]\n";
      return 2;
    }
  }
  if (runs < 1) runs = 1;
  cadinspect::ThreadLimit limit(threads);

  auto mesh = std::make_shared<const cadinspect::Mesh>(WavyHeightField(grid_x, grid_y, 220.0, 164.0));
  cadinspect::Assembly assembly;
  assembly.name = "bench";
  cadinspect::Part part;
  part.name = "height_field";
  part.mesh = mesh;
  assembly.AddPart(part);

  cadinspect::RaycasterOptions raycaster_options;
  raycaster_options.robust = robust;
  raycaster_options.build_quality = quality == "low"      ? cadinspect::RaycasterOptions::BuildQuality::kLow
                                    : quality == "medium" ? cadinspect::RaycasterOptions::BuildQuality::kMedium
                                                          : cadinspect::RaycasterOptions::BuildQuality::kHigh;
  const auto build_start = Clock::now();
  const cadinspect::Raycaster raycaster(assembly, raycaster_options);
  const double build_s = Seconds(build_start);

  const cadinspect::Camera camera = cadinspect::Camera::Pinhole(2104, 1560, 2000, 2000, 1051.5, 779.5);
  const cadinspect::Rigid3 cam_from_world = cadinspect::Rigid3::LookAt(
      Eigen::Vector3d(15, -25, 215), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitY());
  cadinspect::RenderOptions options;
  options.shaded = false;
  options.triangle_id = false;
  options.ray_streams = streams;
  options.tile_size = tile;
  options.raster.tile_size = raster_tile;
  options.method = raycast ? cadinspect::RenderOptions::Method::kRayCast : cadinspect::RenderOptions::Method::kAuto;
  if (part_id_only) options.depth = options.normal = false;

  // Frames rendered into the same buffers (RenderInto), as a simulator or an
  // inspection loop does; then with fresh buffers each time (Render).
  cadinspect::RenderBuffers buffers;
  for (int i = 0; i < warmup; ++i) cadinspect::RenderInto(raycaster, camera, cam_from_world, options, &buffers);
  std::vector<double> times, cpu_times, fresh_times;
  for (int i = 0; i < runs; ++i) {
    const double cpu_start = CpuSeconds();
    const auto start = Clock::now();
    cadinspect::RenderInto(raycaster, camera, cam_from_world, options, &buffers);
    times.push_back(Seconds(start));
    cpu_times.push_back(CpuSeconds() - cpu_start);
  }
  for (int i = 0; i < runs; ++i) {
    const auto start = Clock::now();
    const cadinspect::RenderBuffers fresh = cadinspect::Render(raycaster, camera, cam_from_world, options);
    fresh_times.push_back(Seconds(start));
  }
  const double median = Median(times);
  const double pixels = static_cast<double>(camera.width()) * camera.height();
  const int hits = cv::countNonZero(buffers.part_id >= 0);

  std::printf("threads=%d\n", tbb::info::default_concurrency());
  std::printf("triangles=%zu\n", raycaster.triangle_count());
  std::printf("image=%dx%d\n", camera.width(), camera.height());
  std::printf("method=%s\n", raycast ? "raycast" : "raster (kAuto)");
  std::printf("mode=%s robust=%d quality=%s raster_tile=%d\n", streams ? "rtcIntersect1M" : "rtcIntersect16",
              robust ? 1 : 0, quality.c_str(), raster_tile);
  std::printf("build_s=%.4f\n", build_s);
  std::printf("render_median_s=%.4f\n", median);
  std::printf("render_min_s=%.4f\n", *std::min_element(times.begin(), times.end()));
  std::printf("render_cpu_median_s=%.4f\n", Median(cpu_times));
  std::printf("render_fresh_buffers_median_s=%.4f\n", Median(fresh_times));
  std::printf("mrays_per_s=%.1f\n", pixels / median / 1e6);
  std::printf("hit_fraction=%.4f\n", hits / pixels);

  if (compare) {
    // The other method on the same pixels: identical (part, triangle) and depth within
    // 1e-3 relative where both hit the same triangle.
    cadinspect::RenderOptions other_options = options;
    other_options.triangle_id = true;
    cadinspect::RenderOptions timed_options = other_options;
    other_options.method = raycast ? cadinspect::RenderOptions::Method::kAuto
                                   : cadinspect::RenderOptions::Method::kRayCast;
    const cadinspect::RenderBuffers a = cadinspect::Render(raycaster, camera, cam_from_world, timed_options);
    const cadinspect::RenderBuffers b = cadinspect::Render(raycaster, camera, cam_from_world, other_options);
    long same_id = 0, depth_close = 0, both_hit = 0;
    double max_normal = 0;
    for (int v = 0; v < camera.height(); ++v) {
      for (int u = 0; u < camera.width(); ++u) {
        const bool same = a.part_id.at<int>(v, u) == b.part_id.at<int>(v, u) &&
                          a.triangle_id.at<int>(v, u) == b.triangle_id.at<int>(v, u);
        same_id += same;
        if (!same || a.part_id.at<int>(v, u) < 0) continue;
        ++both_hit;
        const float da = a.depth.at<float>(v, u), db = b.depth.at<float>(v, u);
        depth_close += std::abs(da - db) <= 1e-3f * std::max(std::abs(da), std::abs(db));
        const cv::Vec3f na = a.normal.at<cv::Vec3f>(v, u), nb = b.normal.at<cv::Vec3f>(v, u);
        for (int k = 0; k < 3; ++k) max_normal = std::max(max_normal, static_cast<double>(std::abs(na[k] - nb[k])));
      }
    }
    std::printf("compare_same_part_and_triangle=%.6f\n", same_id / pixels);
    std::printf("compare_depth_within_1e-3=%.6f\n", both_hit ? static_cast<double>(depth_close) / both_hit : 1.0);
    std::printf("compare_max_normal_difference=%.3g\n", max_normal);
  }

  if (!dump_rays.empty()) {
    const std::filesystem::path path(dump_rays);
    const std::vector<float> rays = cadinspect::PixelRaysInWorld(raycaster, camera, cam_from_world);
    const auto n = static_cast<std::size_t>(pixels);
    WriteNpy(path, "<f4", rays.data(), rays.size() * sizeof(float), {n, 6});
    WriteNpy(Sibling(path, ".vertices.npy"), "<f4", mesh->vertices().data(),
             mesh->vertex_count() * 3 * sizeof(float), {mesh->vertex_count(), 3});
    WriteNpy(Sibling(path, ".triangles.npy"), "<u4", mesh->triangles().data(),
             mesh->triangle_count() * 3 * sizeof(std::uint32_t), {mesh->triangle_count(), 3});
    // Pinhole rays have camera-frame z = 1, so the hit distance in units of the
    // direction is the depth.
    std::vector<float> t_hit(n, std::numeric_limits<float>::infinity());
    for (int v = 0; v < camera.height(); ++v)
      for (int u = 0; u < camera.width(); ++u)
        if (buffers.part_id.at<int>(v, u) >= 0)
          t_hit[static_cast<std::size_t>(v) * camera.width() + u] = buffers.depth.at<float>(v, u);
    WriteNpy(Sibling(path, ".t_hit.npy"), "<f4", t_hit.data(), n * sizeof(float), {n});
    std::printf("dumped=%s\n", path.c_str());
  }
  return 0;
}
