// The demo: the whole chain on the embedded sample. It builds the procedural sample
// assembly, plans the inspection's viewpoints and robot path from the CAD (plan.json,
// plan.html), gives the true scene a missing, a misplaced and a wrong part, simulates the
// station (a camera on a robot arm that misses its commanded poses by 1-2 cm, and a
// tracking camera that localises where it really went to about 1.5 px), writes the dataset
// folder, reads it back as any recorded dataset, inspects it (assembly conformity),
// scores the decisions against the truth, and writes the edgelet drawings, side-by-side
// comparison images and a summary.
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/eval/metrics.h"
#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/inspect/assembly/result_json.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/plan/plan_json.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/report/plan_report.h"
#include "cadinspect/report/overlay.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterDemo(CLI::App& app) {
  struct Options {
    std::string out = "demo-out";
    std::uint64_t seed = 1;
    int views = 0;
    bool overwrite = false;
  };
  auto o = std::make_shared<Options>();
  app.add_option("--out", o->out, "output folder")->capture_default_str();
  app.add_option("--seed", o->seed, "sample and defect seed")->capture_default_str();
  app.add_option("--views", o->views, "0: the planned views; N > 0: an orbit of N hand-placed views instead")
      ->capture_default_str();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  return [o]() {
    namespace fs = std::filesystem;
    const fs::path out(o->out);
    PrepareOutputFolder(out, o->overwrite);

    SampleAssemblyOptions sample;
    sample.seed = o->seed;
    const Assembly nominal = MakeSampleAssembly(sample);
    RandomDefectOptions defect_options;
    defect_options.seed = o->seed;
    const TrueScene scene = MakeTrueScene(nominal, MakeRandomDefects(nominal, defect_options));
    ViewSet planned;
    if (o->views > 0) {
      OrbitOptions orbit;
      orbit.count = o->views;
      planned = MakeOrbitViews(nominal, DefaultInspectionCamera(), orbit);
    } else {
      // Where to look, from the CAD alone (paper 000 §5).
      const PlanOptions plan_options;
      const PlanResult plan = PlanInspection(nominal, DefaultInspectionCamera(), plan_options);
      WriteJsonFile(out / "plan.json", PlanToJson(plan, plan_options));
      WritePlanReport(out / "plan.html", plan, nominal);
      std::cout << std::fixed << std::setprecision(1) << "  plan: " << plan.views.size() << " views for "
                << plan.elements.size() << " elements (" << plan_options.views_per_element << " good views each";
      if (plan.ilp_views) std::cout << "; ILP optimum " << *plan.ilp_views;
      std::cout << "), path " << plan.path.length_mm << " mm, cycle " << plan.path.cycle_time_s << " s at "
                << plan_options.path.speed_mm_s << " mm/s\n";
      for (const ElementPlan& e : plan.elements)
        if (!e.inspectable) std::cout << "  plan: " << e.name << " cannot be inspected from any view: " << e.reason << "\n";
      planned = plan.ToViewSet();
    }
    StationOptions station;
    station.seed = o->seed;
    // The camera rides on the simulated robot: the images are taken where the arm really
    // went (9-22 mm from the commanded pose); as on the paper's platform a tracking camera
    // localises it, so the believed pose is the real one with a tracking error (1.5 px).
    station.pose_source = PoseSource::kRobotTracked;
    station.camera.blur_sigma_px = 0.6;
    station.camera.vignetting = 0.15;
    const SimulatedViews simulated = SimulateViews(nominal, scene, planned, station);
    const fs::path dataset_folder = out / "dataset";
    WriteDataset(dataset_folder, nominal, simulated.views, simulated.images, simulated.truth, true);

    // Read it back like any recorded dataset: inspection never sees the true scene.
    DatasetReadOptions read;
    read.read_truth = true;
    const Dataset dataset = ReadDataset(dataset_folder, read);
    const Raycaster nominal_raycaster(dataset.assembly);
    Json summary = {{"assembly", dataset.assembly.name},
                    {"parts", dataset.assembly.parts.size()},
                    {"triangles", dataset.assembly.TriangleCount()},
                    {"views", Json::array()},
                    {"truth", Json::object()}};
    std::cout << "cadinspect demo: sample " << dataset.assembly.name << ", " << dataset.assembly.parts.size()
              << " parts (" << dataset.assembly.InspectedPartIndices().size() << " inspected), "
              << dataset.assembly.TriangleCount() << " triangles\n";
    for (const auto& [name, part] : dataset.truth->parts) {
      summary["truth"][name] = ToString(part.state);
      if (part.state != PartState::kPresent)
        std::cout << "  true scene: " << name << " " << ToString(part.state) << " (" << part.note << ")\n";
    }
    for (const View& view : dataset.views.views) {
      const cv::Mat captured = dataset.LoadImage(view);
      RenderOptions options;
      options.triangle_id = false;
      options.normal = false;
      const RenderBuffers nominal_render =
          Render(nominal_raycaster, dataset.views.CameraOf(view), view.cam_from_world, options);
      cv::Mat expected = GreyToByte(nominal_render.shaded), difference;
      cv::absdiff(captured, expected, difference);
      const double mean_difference = cv::mean(difference)[0];
      difference.convertTo(difference, CV_8U, 4.0);  // amplified 4x to be seen
      cv::Mat row;
      cv::hconcat(std::vector<cv::Mat>{captured, expected, difference}, row);
      cv::Mat small;
      cv::resize(row, small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      WriteImage(out / ("compare_" + view.id + ".png"), small);
      WriteImage(out / ("part_id_" + view.id + ".png"), PartIdToColour(nominal_render.part_id));
      const double error_px = dataset.truth->reprojection_error_px.at(view.id);
      summary["views"].push_back({{"id", view.id},
                                  {"assembly_pixels", cv::countNonZero(nominal_render.part_id >= 0)},
                                  {"mean_abs_difference", mean_difference},
                                  {"believed_pose_error_px", error_px}});
      const int planned_index = planned.FindView(view.id);
      const double missed_mm = (dataset.truth->cam_from_world.at(view.id).Inverse().translation() -
                                planned.views[static_cast<std::size_t>(planned_index)].cam_from_world.Inverse().translation())
                                   .norm();
      std::cout << std::fixed << std::setprecision(2) << "  " << view.id << ": the arm missed its commanded pose by "
                << missed_mm << " mm; tracked pose " << error_px << " px off the real one; mean |captured - nominal render| "
                << mean_difference << " grey levels\n";
    }
    // Inspect the dataset as a recorded one, and score the decisions against the truth.
    // The believed poses are tracked, a pixel or two off: the inspection's defaults
    // refine them on the context's edges.
    const AssemblyInspectionOptions inspection;
    const AssemblyInspector inspector(dataset.assembly, inspection);
    const AssemblyInspectionResult result = inspector.InspectDataset(dataset);
    WriteJsonFile(out / "result.json", ResultToJson(result, inspector.options()));
    for (const ViewInspection& view : result.views)
      std::cout << std::fixed << std::setprecision(2) << "  " << view.id << ": pose refined on the context's edges: median "
                << view.refinement.initial_median_px << " -> " << view.refinement.final_median_px << " px ("
                << (view.refinement.refined ? "accepted" : "rejected: " + view.refinement.stop_reason) << ")\n";
    Confusion confusion;
    std::cout << "  inspection:\n";
    for (const ElementResult& element : result.elements) {
      const PartState state = dataset.truth->parts.at(element.name).state;
      confusion.Add(IsDefective(state), element.decision != Decision::kOk, element.decision == Decision::kUninspectable);
      std::cout << std::fixed << std::setprecision(2) << "    " << std::left << std::setw(14) << element.name
                << std::setw(14) << ToString(element.decision) << std::setw(12) << element.reason << "outline "
                << std::setprecision(0) << 100 * element.support_share << " % supported"
                << (element.pose.measured ? ", offset " : "") << std::setprecision(1);
      if (element.pose.measured) std::cout << element.pose.offset_mm << " mm " << element.pose.offset_deg << " deg";
      std::cout << "  (truth: " << ToString(state) << ")\n";
    }
    for (std::size_t v = 0; v < dataset.views.views.size(); ++v) {
      std::vector<const ElementView*> views;
      for (const ElementResult& e : result.elements) views.push_back(&e.views[v]);
      const View& view = dataset.views.views[v];
      WriteImage(out / ("edgelets_" + view.id + ".png"), DrawEdgelets(dataset.LoadImage(view), views));
    }
    WriteAssemblyReport(out / "report.html", result, dataset, inspector.options(), ReportOptions{});
    summary["metrics"] = confusion.ToJson();
    std::cout << std::setprecision(3) << "  metrics: TP " << confusion.tp << " FP " << confusion.fp << " TN "
              << confusion.tn << " FN " << confusion.fn << "; F-score " << confusion.FScore() << ", specificity "
              << confusion.Specificity() << "\n";
    WriteJsonFile(out / "summary.json", summary);
    std::cout << "report: " << (out / "report.html").string() << "\n";
    std::cout << "wrote " << dataset_folder.string() << " (dataset), plan.json and plan.html (the views), result.json, edgelets_*.png (matched green, "
              << "unmatched red, not considered grey), compare_*.png (captured | nominal render | difference), "
              << "summary.json\n";
    return 0;
  };
}

}  // namespace cadinspect::app
