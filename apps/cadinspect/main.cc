// cadinspect <command> [options]. Exit codes: 0 success, 1 runtime failure, 2 bad usage
// or input (one line on stderr naming the file and the key).
#include <CLI/CLI.hpp>

#include <iostream>
#include <map>

#include "commands.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"
#include "cadinspect/util/memory.h"

namespace {

constexpr const char* kVersion = CADINSPECT_VERSION;

}  // namespace

int main(int argc, char** argv) {
  cadinspect::KeepLargeBlocksForReuse();  // large images freed and allocated again (util/memory.h)
  CLI::App app{"cadinspect: inspect manufactured parts and assemblies against their CAD model"};
  app.require_subcommand(0, 1);
  std::string log_level = "warn";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();

  std::map<CLI::App*, cadinspect::app::Action> actions;
  auto add = [&](const char* name, const char* about, auto registrar) {
    CLI::App* command = app.add_subcommand(name, about);
    actions[command] = registrar(*command);
  };
  CLI::App* help = app.add_subcommand("help", "Show the commands, or one command's options");
  std::string help_topic;
  help->add_option("command", help_topic, "command to describe");
  CLI::App* version = app.add_subcommand("version", "Print the version");
  add("info", "Summarise an assembly (assembly.json, STEP, mesh) or a dataset folder", cadinspect::app::RegisterInfo);
  add("render", "Render depth, part id, triangle id, normal and shaded buffers of an assembly", cadinspect::app::RegisterRender);
  add("plan", "Plan the inspection's viewpoints and robot path from the CAD", cadinspect::app::RegisterPlan);
  add("pores", "Pore inspection of a mesh-screen mold with a robot camera (RoboCam), simulated", cadinspect::app::RegisterPores);
  add("locate", "Locate parts on a table with a 3D then an eye-in-hand 2D camera, simulated (paper 001)", cadinspect::app::RegisterLocate);
  add("turntable", "Surface inspection on a rotating table with a telecentric camera, simulated or recorded (paper 002)", cadinspect::app::RegisterTurntable);
  add("lens", "Headlamp lens inspection: planned poses, stripe lighting, aspect images, judged by the guideline (paper 004)", cadinspect::app::RegisterLens);
  add("simulate", "Simulate the station: write a dataset folder of a sample or given assembly", cadinspect::app::RegisterSimulate);
  add("inspect", "Inspect a dataset: is every element present and correctly mounted?", cadinspect::app::RegisterInspect);
  add("track", "Track a hand-held video against the CAD and inspect its frames (paper 000's tablet)", cadinspect::app::RegisterTrack);
  add("calibrate", "Calibrate a camera from chessboard images (a folder, or live from an Aravis camera)", cadinspect::app::RegisterCalibrate);
  add("capture", "Capture a dataset from a GenICam camera (Aravis), poses from a plan or a robot", cadinspect::app::RegisterCapture);
  add("evaluate", "Score result.json files against truth.json (TP, FP, ..., F-score)", cadinspect::app::RegisterEvaluate);
  add("demo", "Run the whole chain on the embedded sample and write a small report", cadinspect::app::RegisterDemo);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "cadinspect: " << e.what() << " (see cadinspect --help)\n";
    return 2;
  }
  cadinspect::SetLogLevel(log_level);
  try {
    if (app.got_subcommand(version)) {
      std::cout << "cadinspect " << kVersion << "\n";
      return 0;
    }
    if (app.got_subcommand(help) || app.get_subcommands().empty()) {
      if (!help_topic.empty()) {
        for (const auto& [command, action] : actions) {
          if (command->get_name() == help_topic) {
            std::cout << command->help();
            return 0;
          }
        }
        std::cerr << "cadinspect: help: no command named '" << help_topic << "'\n";
        return 2;
      }
      // The whole program's help (App::help() would describe the chosen subcommand).
      std::cout << app.get_formatter()->make_help(&app, "", CLI::AppFormatMode::Normal);
      if (!app.got_subcommand(help)) {
        std::cerr << "cadinspect: expected a command (see above, or cadinspect help)\n";
        return 2;
      }
      return 0;
    }
    for (const auto& [command, action] : actions)
      if (app.got_subcommand(command)) return action();
  } catch (const cadinspect::InputError& e) {
    std::cerr << "cadinspect: error: " << e.what() << "\n";
    return 2;
  } catch (const cadinspect::RuntimeError& e) {
    std::cerr << "cadinspect: failed: " << e.what() << "\n";
    return 1;
  } catch (const cadinspect::InternalError& e) {
    std::cerr << "cadinspect: internal error (please report): " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "cadinspect: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
