// Perforated mesh screens for pore inspection (paper 003, RoboCam): thin 3D-printed
// sheets, flat or curved, with thousands of sub-millimetre through-pores, and molds made
// of several screens (Sample A: five screens, four curved, about 13,000 pores; Sample B:
// one flat screen, about 5,800 pores).
//
// A screen is a sheet of `thickness_mm` about a surface S(u, v) (u, v: millimetres in
// the surface's own parameters). The (u, v) rectangle is cut into a tensor grid of cells
// whose widths vary smoothly (non-uniform layout); every cell away from the solid border
// holds one pore: a regular polygon of the designed area (0.283 mm², ~0.6 mm across)
// centred in the cell with a seeded jitter, cut through the sheet along the surface
// normal. Each pore keeps its id, centre (on S), axis (S's normal) and designed area, and
// every triangle of its cell (top, bottom, wall) maps back to it (triangle_pore), so a
// rendered pixel's triangle names the pore it belongs to.
//
// Clogging fills pores: the true scene's mesh has no hole where a pore is clogged (its
// cell becomes solid), singles and clusters of neighbours, seeded.
//
// Lighting as in the paper §3.1: a backlight under the translucent holder, so a pixel
// whose ray passes through an open pore (or misses the screen) is bright, and the
// printed material is dark.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

enum class ScreenShape { kFlat, kCylinder, kSaddle };
std::string ToString(ScreenShape shape);

struct ScreenOptions {
  std::string name = "screen";
  ScreenShape shape = ScreenShape::kFlat;
  double width_mm = 60, height_mm = 60;  // extent of the (u, v) rectangle, centred on 0
  double thickness_mm = 0.6;
  double pore_area_mm2 = 0.283;          // designed area of every pore
  int pore_sides = 16;                   // the pore polygon (a multiple of 8)
  double pitch_mm = 1.1;                 // mean cell size
  double pitch_variation = 0.15;         // cell sizes vary smoothly by up to this fraction of the pitch
  double jitter = 0.05;                  // pore centre offset in its cell, fraction of the pitch
  double border_mm = 2.0;                // solid frame without pores
  double radius_mm = 80;                 // cylinder radius (axis along v) or saddle radius
  Rigid3 world_from_screen;              // places the screen's (u, v, normal) frame
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<options>", field, ...)
};

struct Pore {
  int id = -1;      // index into MeshScreenModel::pores
  int screen = -1;  // index into MeshScreenModel::screens (== its part index)
  Eigen::Vector3d centre_in_world = Eigen::Vector3d::Zero();  // on the mid-surface
  Eigen::Vector3d axis_in_world = Eigen::Vector3d::UnitZ();   // unit surface normal (the printed "up" side)
  double area_mm2 = 0;                                        // designed
  double diameter_mm = 0;                                     // of the circle of that area
};

struct MeshScreenModel {
  Assembly assembly;                  // one part per screen, all inspected
  std::vector<ScreenOptions> screens;
  std::vector<Pore> pores;
  // Per part: the pore of each triangle (its cell's pore), -1 for border triangles.
  std::vector<std::shared_ptr<const std::vector<int>>> triangle_pore;
  // Per part: the triangles of the sheet's top face (the side the pores' axes point to),
  // ascending: what a camera above the screen inspects (walls and bottom are not).
  std::vector<std::shared_ptr<const std::vector<int>>> top_triangles;

  // The pore a rendered triangle belongs to, -1 when none.
  int PoreOfTriangle(int part, int triangle) const;
  std::size_t TriangleCount() const { return assembly.TriangleCount(); }
};

// One screen; clogged: pore ids (in this screen's own numbering 0..n-1) made solid.
MeshScreenModel MakeMeshScreen(const ScreenOptions& options, const std::set<int>& clogged = {});

// Several screens as one model (pore ids numbered across screens in screen order).
MeshScreenModel MakeMeshScreenModel(const std::vector<ScreenOptions>& screens, const std::set<int>& clogged = {});

// Sample A: a 142 x 142 x 35.7 mm mold of five screens (a flat top, four curved sides),
// about 13,000 pores. Sample B: one flat screen, about 5,800 pores.
std::vector<ScreenOptions> SampleAScreens(std::uint64_t seed = 1);
std::vector<ScreenOptions> SampleBScreens(std::uint64_t seed = 1);

struct CloggingOptions {
  int singles = 200;       // isolated clogged pores
  int clusters = 20;       // clusters of neighbouring clogged pores ...
  int cluster_size = 6;    // ... of about this many pores each
  std::uint64_t seed = 1;

  void Check() const;
};

// Seeded choice of clogged pore ids (global numbering), singles and clusters.
std::set<int> ChooseCloggedPores(const MeshScreenModel& nominal, const CloggingOptions& options);

struct BacklightOptions {
  double backlight = 0.92;   // grey (0..1) seen through open pores and around the screen
  double material = 0.18;    // grey of the printed material lit from the front ...
  double material_shading = 0.12;  // ... plus this times the cosine to the camera axis
};

// Backlit grey image (CV_32FC1, 0..1) of a model seen from cam_from_world: the ideal
// image; the simulator adds blur and noise (sim_camera.h) and the inspection renders
// its references with the same function on the nominal model.
cv::Mat RenderBacklit(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                      const BacklightOptions& options = {});
// The same grey image from buffers already rendered (part_id and normal).
cv::Mat BacklitFromBuffers(const cv::Mat& part_id, const cv::Mat& normal, const BacklightOptions& options = {});

}  // namespace cadinspect
