#include "scene_options.h"

#include <filesystem>

#include "cadinspect/io/assembly_json.h"
#include "cadinspect/plan/plan_json.h"
#include "cadinspect/util/error.h"

namespace cadinspect::app {

void SceneOptions::Add(CLI::App& app, bool assembly_positional) {
  if (assembly_positional)
    app.add_option("assembly", assembly, "assembly.json, a STEP or mesh file, or a dataset folder");
  else
    app.add_option("--assembly", assembly, "assembly.json, a STEP or mesh file, or a dataset folder");
  app.add_option("--sample", sample_seed, "use the procedural sample assembly of this seed instead");
  app.add_option("--elements", sample_elements, "inspected elements of the sample")->capture_default_str();
  app.add_option("--views", views, "views.json with cameras and poses (default: an orbit of generated views)");
  app.add_option("--plan", plan, "plan.json of `cadinspect plan`: use its views");
  app.add_option("--orbit", orbit, "number of generated views around the assembly")->capture_default_str();
  app.add_option("--elevation", elevation_deg, "elevation of generated views, degrees")->capture_default_str();
}

Assembly SceneOptions::LoadAssembly() const {
  if (assembly.empty() == (sample_seed < 0))
    throw InputError("<options>", "--assembly/--sample", "expected exactly one of an assembly path and --sample SEED");
  if (sample_seed >= 0) {
    SampleAssemblyOptions options;
    options.seed = static_cast<std::uint64_t>(sample_seed);
    options.elements = sample_elements;
    return MakeSampleAssembly(options);
  }
  return ReadAnyAssembly(assembly);
}

ViewSet SceneOptions::LoadViews(const Assembly& loaded) const {
  if (!views.empty() && !plan.empty()) throw InputError("<options>", "--views/--plan", "expected at most one of them");
  if (!plan.empty()) return ReadPlanViews(plan);
  if (!views.empty()) return ReadViewsJson(views);
  const std::filesystem::path folder(assembly);
  if (!assembly.empty() && std::filesystem::is_directory(folder) && std::filesystem::exists(folder / "views.json"))
    return ReadViewsJson(folder / "views.json");
  if (orbit < 1 || orbit > 360) throw InputError("<options>", "--orbit", "expected 1..360 views");
  OrbitOptions options;
  options.count = orbit;
  options.elevation_deg = elevation_deg;
  return MakeOrbitViews(loaded, DefaultInspectionCamera(), options);
}

}  // namespace cadinspect::app
