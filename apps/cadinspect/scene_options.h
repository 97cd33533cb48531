// Options shared by the commands that take a scene: an assembly path or a sample, and
// views (a views.json or an orbit of generated views).
#pragma once

#include <CLI/CLI.hpp>

#include <memory>
#include <string>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"

namespace cadinspect::app {

struct SceneOptions {
  std::string assembly;           // assembly.json, STEP, mesh or dataset folder
  long long sample_seed = -1;     // >= 0: the procedural sample of this seed
  int sample_elements = 8;
  std::string views;              // views.json (cameras and poses)
  std::string plan;               // plan.json (cadinspect plan): its views
  int orbit = 4;                  // generated views when no views.json
  double elevation_deg = 55;

  void Add(CLI::App& app, bool assembly_positional);
  Assembly LoadAssembly() const;  // InputError when neither or both are given
  ViewSet LoadViews(const Assembly& assembly) const;
};

}  // namespace cadinspect::app
