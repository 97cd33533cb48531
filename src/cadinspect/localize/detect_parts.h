// 3D detection of parts on a table (paper 001 §3.1.2-3.1.4): the scene cloud in the world
// (table) frame -> crop to the table's bounds -> RANSAC plane, its inliers and what lies
// below removed -> Euclidean clusters, small ones dropped -> per cluster the database
// views nearest by VFH (identity and rough pose), SAC-IA on FPFH from each of them, ICP
// of the cluster onto the model's dense surface -> the best candidate. Beyond the paper,
// each candidate view also gives starts turned about the line of sight (SAC-IA alone
// often lands on a wrong local fit for these few-hundred-point clusters).
//
// Each candidate is scored both ways: the share of the cluster's points that lie on the
// model (scene explained), and the share of the model's points visible from the depth
// camera at that pose (rendered) that the cluster has (model explained). The score is
// the smaller: a small model fitted inside a bigger object explains little of it, a big
// model over a small object is mostly unexplained. Below min_score, or with an RMS above
// max_rms_mm or above max_rms_noise times the sensor's noise measured on the table plane
// (a right model fits within the noise; a similar-sized wrong one, e.g. a can taken for a
// block, does not), the cluster is reported "not recognised".
//
// Beyond the paper: a cluster lying on an object already found (a part cut in pieces by
// the plane removal) is absorbed into it; the best pose is also tried half a turn about
// each object axis (nearly symmetric parts); objects that touch form one cluster; when the best model explains
// itself well but not the whole cluster, its points are removed and the rest clustered
// and matched again (up to max_objects_per_cluster).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "cadinspect/localize/model_database.h"
#include "cadinspect/localize/point_cloud.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct DetectionOptions {
  Eigen::AlignedBox3f crop = Eigen::AlignedBox3f(Eigen::Vector3f(-350, -250, -60), Eigen::Vector3f(350, 250, 300));
  PlaneOptions plane;
  double above_plane_mm = 6.0;      // points within this of the plane (and below) are the table's
  ClusterOptions cluster;
  int vfh_candidates = 4;           // database views tried per cluster and model (nearest by VFH)
  SacIaOptions sac_ia;
  int roll_starts = 0;              // beyond SAC-IA: each candidate view also turned about the line of sight
  int yaw_starts = 12;              // beyond the paper: the models resting on each box face, turned in these steps
  double rest_height_tolerance_mm = 15;  // ... on the faces whose height above the table is the cluster's top within this (0: all faces)
  bool sac_ia_fallback = true;      // SAC-IA's starts only when the resting starts recognise nothing (false: always, with them)
  int quick_icp_iterations = 12;    // ICP on every start, to rank them
  int quick_points = 100;           // of a subsample of the cluster this large
  double quick_correspondence_mm = 25;  // and pairs this far apart (the starts may be centimetres off)
  int max_full_evaluations = 8;     // best starts per model given the full ICP and both scores,
  int full_evaluation_batch = 2;    // this many at a time in rank order, until one scores polish_below (0: all)
  IcpOptions icp;
  double inlier_mm = 5.0;           // a point within this of the other cloud is explained
  double min_score = 0.8;           // both ways (see above)
  double sensor_edge_jump_mm = 20;  // the model's view drops pixels at depth steps larger than this, as the sensor does,
  int sensor_edge_dropout_px = 2;   // and those this close to them (real sensors lose a band: 1-3 px)
  double max_rms_mm = 3.0;          // and at most max_rms_noise times the table's noise (noise_mm)
  double max_rms_noise = 1.5;
  double touching_scene_share = 0.85;  // a recognised model explaining less of its cluster: split
  int max_objects_per_cluster = 3;
  double absorb_share = 0.8;        // a cluster this much on an object found before is part of it
  bool try_half_turns = true;       // also try the best pose turned 180 degrees about each object axis
  double half_turn_margin = 0.05;   // ... fully when its quick share is within this of the best pose's (all when the best is short of polish_below)
  double polish_below = 0.95;       // a best pose scoring below this (right ones score about 0.97-1): it and its
                                    // half turns get reverse_icp_rounds
  double polish_within = 0.25;      // ... when it scores at least min_score less this (a near miss; 1: always)
  int reverse_icp_rounds = 3;       // rounds of model-to-scene ICP, each followed by the forward ICP
  // Beyond the paper (issue 19): what cannot be one of the parts is not matched, and is
  // reported unknown with the reason. The crop box is the work area.
  double work_area_edge_mm = 6;     // a cluster with points this near the work area's sides is cut by them (0: off)
  double max_float_mm = 30;         // a cluster whose lowest point lies higher above the table rests on nothing there (0: off)
  double max_height_mm = 0;         // a cluster reaching higher is no part (0: the largest model's diameter plus inlier_mm; < 0: off)
  double max_rest_gap_mm = 20;      // a model's lowest point at its pose farther than this from the table plane: it does not rest there (0: off)
  // Free space: a model pose through whose surface the sensor saw something farther
  // (more than free_space_mm: the sensor's bias reads up to 13 mm farther) on more than
  // this share of its pixels, those farther than free_space_margin_mm inside its outline,
  // is not there (1: off).
  double free_space_mm = 25;
  double free_space_margin_mm = 8;
  double max_seen_through_share = 0.15;
  int perturb_steps = 2;            // a best pose below min_score: restarts turned +-k * perturb_yaw_deg (k = 1..steps)
  double perturb_yaw_deg = 5;       // about the table's normal (0 steps: none)
  void Check() const;
};

struct DetectedObject {
  bool recognised = false;
  // "recognised"; else why the cluster is unknown: "cut by the work area", "floating",
  // "too tall" (not matched: it cannot be one of the parts), "not resting" (the best
  // model's pose does not rest on the table), "in free space" (the sensor sees through
  // it at that pose), "poor fit" (no model explains it well both ways), "no alignment".
  std::string outcome = "no alignment";
  std::string message;            // why not, or the figures
  int model = -1;                 // database model index
  std::string name;
  Rigid3 world_from_object;
  double rms_mm = 0;
  double scene_explained = 0, model_explained = 0;  // the score is the smaller
  int view = -1;                  // the database view that gave the best start
  int cluster = -1;
  int points = 0;                 // cluster points assigned to this object
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of those points
  PointCloud cloud;               // those points (the scene's frame), for reports
};

struct DetectionResult {
  PlaneFit table;
  double noise_mm = 0;  // RMS of the table's points about its plane, at the database's density
  int scene_points = 0, cropped_points = 0, object_points = 0, clusters = 0;
  std::vector<DetectedObject> objects;
  // crop, plane, cluster, features, match; and match's parts: "match: SAC-IA", "match:
  // starts' short ICP", "match: full ICP and scores", "match: half turns", "match: polish
  // and restarts"
  std::map<std::string, double> seconds;
};

// Free space (DetectionOptions::free_space_mm): the share of the model's pixels at
// world_from_object, seen from `viewpoint` (the sensor's centre), more than margin_mm
// inside its outline, through which `scene` has its nearest point on the pixel's ray more
// than tolerance_mm farther than the model's surface (pixels without a scene point, or
// where the scene is nearer, do not count); 0 when fewer than 20 pixels can be judged.
double SeenThroughShare(const Raycaster& model, const Rigid3& world_from_object, const Eigen::Vector3d& viewpoint,
                        const PointCloud& scene, double tolerance_mm, double margin_mm);

// `meshes[i]` is the mesh of database model i (for the model-explained score);
// `viewpoint_in_world` the depth camera's centre.
DetectionResult DetectParts(const PointCloud& scene_in_world, const ModelDatabase& database,
                            const std::vector<NamedMesh>& meshes, const Eigen::Vector3d& viewpoint_in_world,
                            const DetectionOptions& options = {});

}  // namespace cadinspect
