#include <filesystem>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "scene_options.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect::app {
namespace {

std::vector<int> PartIndices(const Assembly& assembly, const std::vector<std::string>& names,
                             const std::string& option) {
  std::vector<int> indices;
  for (const std::string& name : names) {
    const int index = assembly.FindPart(name);
    if (index < 0) throw InputError("<options>", option, "no part named \"" + name + "\"");
    indices.push_back(index);
  }
  return indices;
}

}  // namespace

Action RegisterRender(CLI::App& app) {
  struct Options {
    SceneOptions scene;
    std::string out;
    std::vector<std::string> view_ids;
    std::vector<std::string> hide, only;
    bool overwrite = false;
  };
  auto o = std::make_shared<Options>();
  o->scene.Add(app, true);
  app.add_option("--out", o->out, "output folder")->required();
  app.add_option("--view", o->view_ids, "render only these view ids");
  app.add_option("--hide", o->hide, "parts to hide (the context image of an element)");
  app.add_option("--only", o->only, "render only these parts");
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  app.footer(
      "Writes per view: <id>_shaded.png, <id>_depth.npy (float32 mm, 0 = no hit), <id>_depth.png\n"
      "(16-bit, near is bright), <id>_part_id.npy (int32, -1 = none), <id>_part_id.png,\n"
      "<id>_triangle_id.npy (int32) and <id>_normal.npy (float32 HxWx3, camera frame).");
  return [o]() {
    const Assembly assembly = o->scene.LoadAssembly();
    const ViewSet views = o->scene.LoadViews(assembly);
    RenderOptions options;
    options.hidden_parts = PartIndices(assembly, o->hide, "--hide");
    options.only_parts = PartIndices(assembly, o->only, "--only");
    for (const std::string& id : o->view_ids)
      if (views.FindView(id) < 0) throw InputError("<options>", "--view", "no view with id \"" + id + "\"");
    PrepareOutputFolder(o->out, o->overwrite);
    const Raycaster raycaster(assembly);
    const std::filesystem::path out(o->out);
    int rendered = 0;
    for (const View& view : views.views) {
      if (!o->view_ids.empty() &&
          std::find(o->view_ids.begin(), o->view_ids.end(), view.id) == o->view_ids.end())
        continue;
      const RenderBuffers buffers = Render(raycaster, views.CameraOf(view), view.cam_from_world, options);
      WriteImage(out / (view.id + "_shaded.png"), GreyToByte(buffers.shaded));
      WriteNpy(out / (view.id + "_depth.npy"), buffers.depth);
      WriteImage(out / (view.id + "_depth.png"), DepthToVisual16(buffers.depth));
      WriteNpy(out / (view.id + "_part_id.npy"), buffers.part_id);
      WriteImage(out / (view.id + "_part_id.png"), PartIdToColour(buffers.part_id));
      WriteNpy(out / (view.id + "_triangle_id.npy"), buffers.triangle_id);
      WriteNpy(out / (view.id + "_normal.npy"), buffers.normal);
      const int covered = cv::countNonZero(buffers.part_id >= 0);
      std::cout << view.id << ": " << covered << " pixels on the assembly\n";
      ++rendered;
    }
    std::cout << "rendered " << rendered << " view(s) of " << assembly.name << " into " << o->out << "\n";
    return 0;
  };
}

}  // namespace cadinspect::app
