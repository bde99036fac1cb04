// The subcommands of `bodyslam`. Each command file (cmd_<name>.cc) defines one Register function
// that adds its CLI11 subcommand, its options and a callback. Callbacks throw bodyslam::UsageError
// (exit 2) for usage/config problems and bodyslam::Error (exit 1) for failures; main() maps them.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace bodyslam {
class ConfigSource;
}

namespace bodyslam::exe {

// Thrown by a command that finished without an error but must exit non-zero (e.g. a training run
// stopped by SIGINT exits 130 after writing its checkpoint).
struct ExitWith {
  int code;
};

// `--config FILE` and repeatable `--set key.path=value`, shared by every command.
struct ConfigArgs {
  std::filesystem::path config;
  std::vector<std::string> sets;
};
void AddConfigOptions(CLI::App* command, ConfigArgs* args);
// The config file (if any) with `extra` overrides (from dedicated flags) then `--set` applied.
ConfigSource BuildConfigSource(const ConfigArgs& args, const std::vector<std::string>& extra = {});

void RegisterSynth(CLI::App& app);
void RegisterTrain(CLI::App& app);
void RegisterExport(CLI::App& app);
void RegisterInfer(CLI::App& app);
void RegisterDepth(CLI::App& app);
void RegisterEval(CLI::App& app);
void RegisterAblate(CLI::App& app);
void RegisterBench(CLI::App& app);
void RegisterLaunch(CLI::App& app);
void RegisterConvert(CLI::App& app);

}  // namespace bodyslam::exe
