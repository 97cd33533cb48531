// Simulated turntable station (paper 002, issue 7): a specular metal part turning on a
// table under a fixed telecentric camera and fixed lights, with scratches and dents
// rendered as fine changes of the surface normal, and checkerboard images for the
// calibration.
//
// Frames: `table` has its origin on the rotation axis, z up along the axis, the table
// surface at z = 0. A part rests with its frame's z = 0 on the table; at table angle a
// (degrees, counter-clockwise seen from above) table_from_part(a) = Rz(a) *
// table_from_part(0). Frame k is taken at a = k * angle_step_deg.
//
// Rendering: the part's depth, face normal and triangle through the one renderer
// (render/renderer.h), then per pixel the surface point in the part frame, its normal
// changed where a defect lies, its albedo varied smoothly over the part (the surface's
// own colour differences, which the discrimination must tolerate) and shaded by
// render/shading.h's Blinn-Phong. The table is a dark matte plane (the part's shadow on
// it is not rendered). Sensor noise: seeded Gaussian per pixel and frame, 8-bit.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/shading.h"

namespace cadinspect {

// The sample part of the simulated turntable: an L-profile block (a 30 x 18 x 8 mm base
// with a 14 x 18 x 6 mm step on its -x end; 30.0 x 18.0 x 14.0 mm, about the paper's
// 30.7 x 17.7 x 14.5 mm). Part frame: origin at the centre of its bottom face, x along
// its length, z up; the bottom face lies at z = 0. Its flat faces are the surfaces the
// inspection tracks: the base top (z = 8), the step top (z = 14), the step's riser
// (x = -1) and the four sides.
Mesh MakeTurntablePart();

// A defect on one flat face of the part, in the part frame.
struct TurntableDefect {
  enum class Kind { kScratch, kDent };
  Kind kind = Kind::kScratch;
  std::string name;
  Eigen::Vector3d face_normal = Eigen::Vector3d::UnitZ();  // outward unit normal of its face
  // Scratch: a V groove from `start` to `end` (a rectangle of the face, square ends),
  // `width_mm` wide, whose walls tilt the normal by `slope_deg` towards the groove's
  // centre line.
  // Dent: a round hollow centred on `start`, radius R = `width_mm` / 2, whose wall
  // tilts the normal towards the centre by min_slope_deg + (slope_deg - min_slope_deg)
  // * r / R at a distance r from the centre (a bowl with a sharp rim).
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
  double width_mm = 0.3;
  double slope_deg = 10.0;
  double min_slope_deg = 4.0;  // dents only

  // Distance (mm) in the face's plane from `point_in_part` to the defect's area; 0
  // inside. Infinity when the point is not on the defect's face plane (0.05 mm).
  double Distance(const Eigen::Vector3d& point_in_part) const;
  // The changed normal at a point of its face, or false when the point is outside.
  bool PerturbNormal(const Eigen::Vector3d& point_in_part, Eigen::Vector3d* normal) const;
  // Area of the defect, mm^2.
  double AreaMm2() const;
};
std::string ToString(TurntableDefect::Kind kind);

// The test parts: "scratches" (one deep, one fine), "dent", "clean".
std::vector<TurntableDefect> TurntableSampleDefects(const std::string& part_name);

struct TurntableStationOptions {
  int width = 800;                 // image width, px
  int height = 600;                // image height, px
  double px_per_mm = 12.0;         // fx = fy: magnification / pixel size
  double tilt_deg = 35.0;          // optical axis from the table's vertical
  double standoff_mm = 100.0;      // camera origin to the table centre (telecentric: any)
  double aim_height_mm = 5.0;      // the image centre looks at this height on the axis
  double angle_step_deg = 1.0;     // alpha: the table turns this much between frames
  Material part_material{0.35, 0.9, 200.0};  // polished metal
  double albedo_variation = 0.08;  // relative amplitude of the part's smooth colour changes
  double table_albedo = 0.04;      // matte black table
  ShadingOptions lighting = DefaultLighting();
  double noise_sigma = 1.5;        // sensor noise, grey levels (8-bit)
  // Each pixel integrates its area: the light of n x n sub-pixel samples averaged (1:
  // the pixel centre only), so that neighbouring faces, the table and the background
  // mix in the pixels along an edge as a real sensor mixes them (issue 21).
  int pixel_samples = 1;
  double blur_sigma_px = 0;        // optical blur: a Gaussian of this sigma before the noise
  // Roughness varying over a face (issue 21): the specular exponent changed smoothly over
  // the part by this relative amplitude (waves of 6..20 mm, as the colour's), so that the
  // glint's height and width change across a face. 0..0.9.
  double shininess_variation = 0;
  // Rounded (broken) convex edges: the shading normal near a convex crease of the mesh
  // tilts as on a fillet of this radius, about the crease, towards the next face (the
  // outline stays the mesh's: a fillet drawn by its normals, as a normal map). 0: sharp.
  double edge_radius_mm = 0;
  std::uint64_t seed = 1;          // noise and colour pattern

  // A coaxial (ring) light, one light from straight above and one from 15 degrees off the
  // vertical on the side away from the camera.
  static ShadingOptions DefaultLighting();
  void Check() const;  // InputError("<options>", field, ...)
};

// Checkerboard on the table for the calibration: `squares_x` x `squares_y` squares of
// `square_mm` in a white margin one square wide, centred `offset_mm` from the axis,
// seen at several table angles.
struct TurntableBoard {
  int squares_x = 10;  // the square at the origin's outside is black; one count even, one
  int squares_y = 7;   // odd, so a half turn does not map the board onto itself
  double square_mm = 3.0;
  Eigen::Vector2d offset_mm = Eigen::Vector2d(2.0, -1.5);  // board centre from the axis
  double yaw_deg = 0.0;            // board rotation on the table at angle 0 (0: square to
                                   // the table's axes, which then are the board's)
  // Inner corners (squares_x - 1) x (squares_y - 1), row-major from the board origin, in
  // the board frame (z = 0; the board frame's origin is the first inner corner).
  std::vector<Eigen::Vector3d> InnerCorners() const;
  // table_from_board at table angle 0.
  Rigid3 TableFromBoard() const;
};

class TurntableStation {
 public:
  TurntableStation(std::shared_ptr<const Mesh> part, const Rigid3& table_from_part,
                   std::vector<TurntableDefect> defects, const TurntableStationOptions& options);

  const Camera& camera() const { return camera_; }
  const Rigid3& cam_from_table() const { return cam_from_table_; }
  const Rigid3& table_from_part() const { return table_from_part_; }  // at angle 0
  const std::vector<TurntableDefect>& defects() const { return defects_; }
  const TurntableStationOptions& options() const { return options_; }
  int frame_count() const;  // 360 / angle_step_deg, rounded
  double AngleDeg(int frame) const { return frame * options_.angle_step_deg; }
  static Rigid3 TableRotation(double angle_deg);

  // The 8-bit grey image of frame k (deterministic: the same k gives the same image).
  cv::Mat Image(int frame) const;
  // The board on the (empty) table at `angle_deg`, 8-bit grey, anti-aliased.
  cv::Mat BoardImage(const TurntableBoard& board, double angle_deg) const;

  // What the shading sees at a point of a face (part frame): the normal, bent by the
  // rounded edges and then by a defect there, and the material with the part's colour and
  // roughness changes. face_normal: the face's unit normal.
  Eigen::Vector3d ShadingNormal(const Eigen::Vector3d& point_in_part, const Eigen::Vector3d& face_normal) const;
  Shader::SurfaceMaterial MaterialAt(const Eigen::Vector3d& point_in_part) const;

 private:
  double Albedo(const Eigen::Vector3d& point_in_part) const;
  // A convex crease of the part: the segment a-b, the normals of its two faces, its
  // dihedral angle and the fillet's extent on each face (edge_radius * tan(angle / 2)).
  struct RoundedEdge {
    Eigen::Vector3d a, b, normal_1, normal_2;
    double angle = 0, extent_mm = 0;
  };

  std::shared_ptr<const Mesh> part_;
  Rigid3 table_from_part_;
  std::vector<TurntableDefect> defects_;
  TurntableStationOptions options_;
  Camera camera_;
  Rigid3 cam_from_table_;
  std::unique_ptr<Raycaster> raycaster_;  // the part alone, world = part frame
  std::vector<Eigen::Vector4d> colour_waves_;  // (kx, ky, kz, phase) per wave, part frame
  std::vector<Eigen::Vector4d> roughness_waves_;
  std::vector<RoundedEdge> rounded_edges_;  // empty unless edge_radius_mm > 0
};

}  // namespace cadinspect
