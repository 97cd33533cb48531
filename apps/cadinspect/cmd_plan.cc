// cadinspect plan: offline viewpoint planning from the CAD (paper 000 §5).
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/plan/plan_json.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/report/plan_report.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {
Action RegisterPlan(CLI::App& app) {
  struct Options {
    std::string assembly, camera, camera_id, out, html;
    bool overwrite = false;
    PlanOptions plan;
    std::vector<double> weights;
  };
  auto o = std::make_shared<Options>();
  PlanOptions& p = o->plan;
  app.add_option("assembly", o->assembly, "assembly.json, a STEP or mesh file, or a dataset folder")->required();
  app.add_option("--camera", o->camera,
                 "camera.json (a camera object as in views.json) or a views.json (default: the simulated station's "
                 "inspection camera)");
  app.add_option("--camera-id", o->camera_id, "which camera of a views.json with several");
  app.add_option("--out", o->out, "plan.json to write")->required();
  app.add_option("--html", o->html, "the plan's HTML page (default: next to --out, .html)");
  app.add_flag("--overwrite", o->overwrite, "replace existing plan files");
  app.add_option("--radius", p.candidates.radius_mm, "ρ, the candidates' distance to the element's centre, mm (0: from --fill)")->capture_default_str();
  app.add_option("--fill", p.candidates.fill, "with --radius 0: the element's bounding sphere spans this fraction of the image")->capture_default_str();
  app.add_option("--longitude-step", p.candidates.longitude_step_deg, "candidate longitude step, degrees")->capture_default_str();
  app.add_option("--longitude-min", p.candidates.longitude_min_deg, "degrees")->capture_default_str();
  app.add_option("--longitude-max", p.candidates.longitude_max_deg, "degrees")->capture_default_str();
  app.add_option("--colatitude-step", p.candidates.colatitude_step_deg, "candidate colatitude step, degrees")->capture_default_str();
  app.add_option("--colatitude-min", p.candidates.colatitude_min_deg, "degrees from the up axis")->capture_default_str();
  app.add_option("--colatitude-max", p.candidates.colatitude_max_deg, "degrees from the up axis")->capture_default_str();
  app.add_option("--weights", o->weights, "w_v w_p w_s of f_score (sum 1; default 0.5 0.25 0.25)")->expected(3);
  app.add_option("--k", p.views_per_element, "good views wanted per element")->capture_default_str();
  app.add_option("--good-fraction", p.good_fraction, "a view is good for an element at this fraction of its best f_score")->capture_default_str();
  app.add_option("--offers", p.offers_per_element, "views each element offers to the set cover")->capture_default_str();
  app.add_option("--min-separation", p.min_separation_deg, "degrees between the views one element offers")->capture_default_str();
  app.add_option("--ilp-max-views", p.ilp.max_views, "solve the ILP optimum when at most this many views are offered")->capture_default_str();
  app.add_option("--speed", p.path.speed_mm_s, "robot speed, mm/s")->capture_default_str();
  app.add_option("--dwell", p.path.dwell_s, "time at each view, s")->capture_default_str();
  app.add_flag("!--open-path", p.path.closed, "the path does not return to its first view");
  // What the inspection will use (defaults equal to `cadinspect inspect`'s).
  app.add_option("--crease", p.scoring.edgelets.crease_angle_deg, "dihedral angle of a CAD crease, degrees")->capture_default_str();
  app.add_option("--spacing-px", p.scoring.view_edgelets.spacing_px, "edgelet spacing in the image, px")->capture_default_str();
  app.add_option("--search", p.scoring.search_half_length_px, "search line half length, px")->capture_default_str();
  app.add_option("--min-considered", p.scoring.min_considered, "considered edgelets needed to inspect in a view")->capture_default_str();
  app.add_flag("!--no-silhouettes", p.scoring.view_edgelets.silhouettes, "no silhouette edgelets");
  return [o]() {
    namespace fs = std::filesystem;
    if (!o->weights.empty()) {
      o->plan.scoring.w_visibility = o->weights[0];
      o->plan.scoring.w_parasite = o->weights[1];
      o->plan.scoring.w_shape = o->weights[2];
    }
    o->plan.Check();
    const fs::path out(o->out);
    const fs::path html = o->html.empty() ? fs::path(out).replace_extension(".html") : fs::path(o->html);
    if (out.extension() != ".json") throw InputError("<options>", "--out", "expected a .json file name");
    if (html == out) throw InputError("<options>", "--html", "expected a file other than --out");
    for (const fs::path& f : {out, html})
      if (fs::exists(f) && !o->overwrite)
        throw InputError(f.string(), "<file>", "a file that does not exist yet (or --overwrite to replace it)");
    const Assembly assembly = ReadAnyAssembly(o->assembly);
    if (assembly.InspectedPartIndices().empty())
      throw InputError(o->assembly, "parts[].inspect", "at least one part to inspect");
    const Camera camera = o->camera.empty() ? DefaultInspectionCamera() : ReadCameraFile(o->camera, o->camera_id);
    const PlanResult plan = PlanInspection(assembly, camera, o->plan);
    WriteJsonFile(out, PlanToJson(plan, o->plan));
    PlanReportOptions report;
    report.path_image.path = o->plan.path;  // closed or not, detours: as planned
    report.sphere.up_in_world = o->plan.candidates.up_in_world;
    WritePlanReport(html, plan, assembly, report);
    std::cout << std::fixed << std::setprecision(2) << "plan " << assembly.name << ": " << plan.candidate_count()
              << " candidates, " << plan.offered_views << " offered views, " << plan.views.size() << " chosen";
    if (plan.ilp_views) std::cout << " (ILP optimum " << *plan.ilp_views << ")";
    std::cout << "; path " << plan.path.length_mm << " mm, cycle " << plan.path.cycle_time_s << " s; planned in "
              << plan.seconds << " s\n";
    int not_inspectable = 0;
    for (const ElementPlan& e : plan.elements) {
      std::cout << "  " << std::left << std::setw(16) << e.name;
      if (!e.inspectable) {
        ++not_inspectable;
        std::cout << "NOT INSPECTABLE from any view: " << e.reason << "\n";
        continue;
      }
      std::cout << e.views.size() << " view(s):";
      for (int v : e.views) std::cout << " " << plan.views[static_cast<std::size_t>(v)].id;
      std::cout << "\n";
    }
    std::cout << "wrote " << out.string() << " and " << html.string() << "\n";
    if (not_inspectable > 0) std::cout << not_inspectable << " element(s) cannot be inspected from any candidate view\n";
    return 0;
  };
}

}  // namespace cadinspect::app
