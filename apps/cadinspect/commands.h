// The commands of the cadinspect program. Each parses its options into structs and calls
// library functions; the CLI layer only translates failures into messages and exit codes.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace cadinspect {
struct AssemblyInspectionOptions;
}  // namespace cadinspect

namespace cadinspect::app {

// A command registers its sub-app and returns the action to run when it was chosen.
using Action = std::function<int()>;

Action RegisterInfo(CLI::App& app);
Action RegisterRender(CLI::App& app);
Action RegisterSimulate(CLI::App& app);
Action RegisterDemo(CLI::App& app);
Action RegisterInspect(CLI::App& app);
Action RegisterEvaluate(CLI::App& app);
Action RegisterPlan(CLI::App& app);
Action RegisterPores(CLI::App& app);
Action RegisterLocate(CLI::App& app);
Action RegisterTurntable(CLI::App& app);
Action RegisterLens(CLI::App& app);
Action RegisterTrack(CLI::App& app);
Action RegisterCapture(CLI::App& app);
Action RegisterCalibrate(CLI::App& app);

// The inspection's options (cmd_inspect.cc), shared by the commands that inspect.
void AddInspectionOptions(CLI::App& app, AssemblyInspectionOptions* o, bool decision_option);
// `--camera aravis` or `aravis:ID` (cmd_capture.cc) into the Aravis camera id ("" for the
// first found); InputError("<option>", "--camera", ...) otherwise.
std::string AravisIdFromOption(const std::string& camera);
// A progress bar on stderr, redrawn in place: "\r<what> [####    ] done/total", or
// "\r<what> done" when the total is unknown (total <= 0).
void ShowProgress(const std::string& what, int done, int total);

}  // namespace cadinspect::app
