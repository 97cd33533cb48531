// The photometric term on an analytic scene: a box whose faces carry a known smooth
// texture (a function of the world point), imaged by ray casting at exact poses. Its
// Gauss-Newton steps alone, from a keyframe at one pose, must reach the exact pose of
// another frame, also under a change of gain and offset; points the frame cannot see are
// not used.
#include "cadinspect/localize/photometric_term.h"

#include <gtest/gtest.h>

#include <cmath>

#include "cadinspect/compare/gradient_evidence.h"
#include "cadinspect/compare/image_edges.h"
#include "cadinspect/compare/view_edgelets.h"
#include "cadinspect/geometry/primitives.h"
#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

using testing::kDeg;

double Texture(const Eigen::Vector3d& p) {
  return 120 + 70 * std::sin(0.07 * p.x() + 0.05 * p.y() - 0.04 * p.z()) +
         40 * std::cos(0.06 * p.z() - 0.05 * p.x() + 0.08 * p.y());
}

struct TexturedBox {
  Assembly assembly;
  Camera camera = Camera::Pinhole(480, 360, 520, 520, 239.5, 179.5);
  Rigid3 key = Rigid3::LookAt({260, -280, 190}, {0, 0, 0},
                              {0, 0, 1});  // the keyframe's camera: three faces seen
  std::unique_ptr<Raycaster> raycaster;
  // The camera moved from the keyframe's by (mm, mm, mm, deg, deg, deg) of a left twist.
  Rigid3 Moved(double x, double y, double z, double rx, double ry, double rz) const {
    Eigen::Matrix<double, 6, 1> twist;
    twist << x, y, z, rx * kDeg, ry * kDeg, rz * kDeg;
    return Rigid3::Exp(twist) * key;
  }
  TexturedBox() {
    Part box;
    box.name = "box";
    box.mesh = std::make_shared<Mesh>(MakeCenteredBox(Eigen::Vector3d(100, 80, 60)));
    assembly.AddPart(box);
    raycaster = std::make_unique<Raycaster>(assembly);
  }
  // The frame at `cam_from_world`: the texture where a ray meets the box, a dark background.
  cv::Mat Image(const Rigid3& cam_from_world, double gain = 1, double offset = 0) const {
    cv::Mat image(camera.height(), camera.width(), CV_8UC1);
    std::vector<Ray3> rays;
    const Rigid3 world_from_cam = cam_from_world.Inverse();
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const Ray3 r = camera.Unproject(Eigen::Vector2d(x, y));
        rays.push_back(
            {world_from_cam * r.origin, world_from_cam.Rotate(r.direction).normalized()});
      }
    const std::vector<RayHit> hits = raycaster->Cast(rays);
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const std::size_t k = static_cast<std::size_t>(y * image.cols + x);
        const double v = hits[k].hit()
                             ? Texture(rays[k].origin +
                                       static_cast<double>(hits[k].distance) * rays[k].direction)
                             : 25.0;
        image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(gain * v + offset);
      }
    return image;
  }
};

double PixelsApart(const TexturedBox& scene, const Rigid3& a, const Rigid3& b) {
  double sum = 0;
  int n = 0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner(c & 1 ? 50 : -50, c & 2 ? 40 : -40, c & 4 ? 30 : -30);
    Eigen::Vector2d pa, pb;
    if (scene.camera.Project(a * corner, &pa) && scene.camera.Project(b * corner, &pb))
      sum += (pa - pb).squaredNorm(), ++n;
  }
  return std::sqrt(sum / n);
}

TEST(PhotometricTermTest, AlignsAFrameToTheKeyframeOnTheCad) {
  const TexturedBox scene;
  const Rigid3& key = scene.key;
  // The frame: the camera moved 4 mm and turned 1.5 degrees.
  const Rigid3 truth = scene.Moved(3, -2, 1.5, 0.6, -1.2, 0.5);
  PhotometricOptions options;
  options.weight = 1;
  const PhotometricTemplate keyframe = BuildPhotometricTemplate(
      HalvingPyramid(scene.Image(key), 2), scene.assembly.WorldBoundingBox(), scene.camera, key,
      *scene.raycaster, options);
  ASSERT_GT(keyframe.points_in_world.size(), 300u);
  ASSERT_EQ(keyframe.grey.size(), 2u);
  // Every point lies on the box's surface, and its grey level is the texture's there.
  double worst_grey = 0;
  for (std::size_t i = 0; i < keyframe.points_in_world.size(); ++i) {
    const Eigen::Vector3d& p = keyframe.points_in_world[i];
    const double out = std::max({std::abs(p.x()) - 50, std::abs(p.y()) - 40, std::abs(p.z()) - 30});
    EXPECT_NEAR(out, 0.0, 1e-3);
    worst_grey = std::max(worst_grey, std::abs(keyframe.grey[0][i] - Texture(p)));
  }
  EXPECT_LT(worst_grey,
            4.0);  // bilinear on an 8-bit image of a texture of about 10 grey levels a pixel
  const std::vector<cv::Mat> frame = HalvingPyramid(scene.Image(truth), 2);
  const PhotometricTerm term(keyframe, frame, scene.assembly, scene.camera, key, *scene.raycaster,
                             options);
  EXPECT_GT(term.visible_share(), 0.95);
  ASSERT_GT(PixelsApart(scene, key, truth), 8.0);
  const Rigid3 aligned = AlignPhotometric(term, key, 2, true);
  EXPECT_LT(PixelsApart(scene, aligned, truth), 0.1);
  EXPECT_LT(term.last_median_abs(), 1.5);

  // A brighter exposure: the gain and offset are fitted, the pose is the same.
  const std::vector<cv::Mat> brighter = HalvingPyramid(scene.Image(truth, 1.25, -12), 2);
  const PhotometricTerm gained(keyframe, brighter, scene.assembly, scene.camera, key,
                               *scene.raycaster, options);
  EXPECT_LT(PixelsApart(scene, AlignPhotometric(gained, key, 2, true), truth), 0.15);
}

TEST(PhotometricTermTest, LeavesOutWhatTheFrameCannotSee) {
  const TexturedBox scene;
  const Rigid3& key = scene.key;
  PhotometricOptions options;
  options.weight = 1;
  const PhotometricTemplate keyframe = BuildPhotometricTemplate(
      HalvingPyramid(scene.Image(key), 2), scene.assembly.WorldBoundingBox(), scene.camera, key,
      *scene.raycaster, options);
  // From the opposite side the keyframe's three faces are all hidden.
  const Rigid3 behind = Rigid3::LookAt({-260, 280, -190}, {0, 0, 0}, {0, 0, 1});
  const std::vector<cv::Mat> frame = HalvingPyramid(scene.Image(behind), 2);
  const PhotometricTerm term(keyframe, frame, scene.assembly, scene.camera, behind,
                             *scene.raycaster, options);
  EXPECT_EQ(term.visible(), 0);
  EXPECT_EQ(term.Build(behind, 0, true).inliers, 0);
  // The part is not context (it is the context here: inspect false); as an element under
  // test its points are left out unless every part is used.
  Assembly tested;
  Part element = scene.assembly.parts[0];
  element.inspect = true;
  tested.AddPart(element);
  const PhotometricTerm on_element(keyframe, HalvingPyramid(scene.Image(key), 2), tested,
                                   scene.camera, key, *scene.raycaster, options);
  EXPECT_GT(on_element.visible(), 300);
  EXPECT_EQ(on_element.Build(key, 0, false).inliers, 0);
  EXPECT_GT(on_element.Build(key, 0, true).inliers, 300);
}

// Jointly with the edges (RefinePoseOnEdges with the term): where the two agree the
// refinement lands on the exact pose; where the keyframe's pose is 1.5 mm off (its grey
// levels then sit on the wrong CAD points), the result lies between the edges' pose and
// the term's own, nearer the term's as its weight grows.
TEST(PhotometricTermTest, JointWithTheEdgesItWeighsAsItsWeightSays) {
  const TexturedBox scene;
  const Rigid3& key = scene.key;
  const Rigid3 truth = scene.Moved(1.5, -1, 0.5, 0.3, -0.5, 0.2);
  const cv::Mat image = scene.Image(truth);
  const std::vector<cv::Mat> frame = HalvingPyramid(image, 2);
  const GradientEvidence evidence = ComputeGradientEvidence(image);
  const ImageEdges edges = evidence.AsImageEdges();
  const std::vector<const ImageEdges*> pyramid = {&edges};
  const auto models = ComputeEdgeletModels(scene.assembly);
  const Part& box = scene.assembly.parts[0];
  const std::vector<std::vector<Edgelet>> edgelets = {
      SelectViewEdgelets(*models[0], *box.mesh, box.world_from_part, scene.camera, key, {})};
  PoseRefinementOptions refine;
  refine.max_iterations = 20;
  const FilterOptions filter;
  auto refined = [&](const PhotometricTemplate& keyframe, double weight, int* extra_inliers) {
    PhotometricOptions options;
    options.weight = weight;
    const PhotometricTerm term(keyframe, frame, scene.assembly, scene.camera, key, *scene.raycaster,
                               options);
    const PoseRefinementResult result =
        RefinePoseOnEdges(pyramid, scene.camera, key, scene.assembly, *scene.raycaster, edgelets,
                          refine, filter, &term);
    EXPECT_TRUE(result.refined) << result.stop_reason;
    *extra_inliers = result.extra_inliers;
    return result.cam_from_world;
  };
  PhotometricOptions options;
  const std::vector<cv::Mat> key_images = HalvingPyramid(scene.Image(key), 2);
  const PhotometricTemplate right = BuildPhotometricTemplate(
      key_images, scene.assembly.WorldBoundingBox(), scene.camera, key, *scene.raycaster, options);
  int inliers = 0;
  const double edges_alone = PixelsApart(scene, refined(right, 0.0, &inliers), truth);
  EXPECT_EQ(inliers, 0);
  EXPECT_LT(edges_alone, 0.3);
  EXPECT_LT(PixelsApart(scene, refined(right, 0.5, &inliers), truth), 0.3);
  EXPECT_GT(inliers, 300);

  // The keyframe's grey levels on points 1.5 mm off: the term alone lands elsewhere.
  const Rigid3 shifted = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1.5, 0, 0)) * key;
  PhotometricTemplate wrong =
      BuildPhotometricTemplate(key_images, scene.assembly.WorldBoundingBox(), scene.camera, shifted,
                               *scene.raycaster, options);
  options.weight = 1;
  const PhotometricTerm alone_term(wrong, frame, scene.assembly, scene.camera, key,
                                   *scene.raycaster, options);
  const Rigid3 alone = AlignPhotometric(alone_term, key, 2, true);
  const double term_alone = PixelsApart(scene, alone, truth);
  ASSERT_GT(term_alone, 1.0);
  // Farther from the exact pose, nearer the term's own, as the weight grows (0.21 px at
  // 0.5 and 1.9 px at 4 when written, the term alone 1.9 px: the edges are the sharper).
  double previous_off = edges_alone,
         previous_to_alone = PixelsApart(scene, refined(wrong, 0.0, &inliers), alone);
  for (const double weight : {0.5, 2.0, 4.0}) {
    const Rigid3 pose = refined(wrong, weight, &inliers);
    const double off = PixelsApart(scene, pose, truth), to_alone = PixelsApart(scene, pose, alone);
    EXPECT_GT(off, previous_off + 0.05) << "weight " << weight;
    // Nearer the term's own minimum, until within the joint solve's precision of it (its
    // 12 damped steps: 0.09 px at weight 2, 0.13 px at 4 when written).
    EXPECT_LT(to_alone, std::max(previous_to_alone, 0.15)) << "weight " << weight;
    EXPECT_LT(off, term_alone + 0.05) << "weight " << weight;
    previous_off = off;
    previous_to_alone = to_alone;
  }
}

TEST(PhotometricTermTest, ChecksItsOptions) {
  PhotometricOptions options;
  options.weight = -1;
  testing::ExpectInputErrorKey([&] { options.Check(); }, "photometric_weight");
  options = {};
  options.levels = 0;
  testing::ExpectInputErrorKey([&] { options.Check(); }, "photometric_levels");
  options = {};
  options.keyframe_visible_share = 1.5;
  testing::ExpectInputErrorKey([&] { options.Check(); }, "photometric_keyframe_visible_share");
}

}  // namespace
}  // namespace cadinspect
