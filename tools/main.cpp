// stylecast: format tools, topics, launch, keys and the proxy in one front end that links no
// libtorch, so that it starts at once on a robot computer. The commands that run or train the
// networks with libtorch (train, eval, predict, model) are in stylecast-ml, beside this binary:
// `stylecast train ...` runs it with the same arguments (ml_main.cpp).
#include <unistd.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"

namespace {

struct MlCommand {
  const char* name;
  const char* description;
};
// What stylecast-ml implements (listed in --help here too; kept in step by TrainCli tests).
constexpr std::array<MlCommand, 5> kMlCommands{{
    {"train", "Train a motion model from a configuration file (stylecast-ml)"},
    {"train-classifier", "Train the style classifier of `stylecast eval style` (stylecast-ml)"},
    {"eval", "Benchmarks: Human3.6M error, style imitation, your own BVH takes, the spread (stylecast-ml)"},
    {"predict", "Predict or generate motion with a trained model (stylecast-ml)"},
    {"model", "Model directories: export the weights for the node (stylecast-ml)"},
}};

bool is_ml_command(const char* arg) {
  for (const auto& c : kMlCommands)
    if (std::strcmp(arg, c.name) == 0) return true;
  return false;
}

/// Replaces this process with stylecast-ml from this binary's directory; returns only on failure.
int run_ml(int argc, char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path ml = (ec ? std::filesystem::path(argv[0]) : self).parent_path() / "stylecast-ml";
  std::vector<char*> args(argv, argv + argc);
  args.push_back(nullptr);
  ::execv(ml.c_str(), args.data());
  std::cerr << "stylecast: '" << argv[1] << "' is a command of stylecast-ml (it needs libtorch), which cannot be run at "
            << ml.string() << ": " << std::strerror(errno) << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && is_ml_command(argv[1])) return run_ml(argc, argv);
  CLI::App app{
      "stylecast: style-conditioned human motion prediction for robots.\n"
      "Run 'stylecast COMMAND --help' for the options of each command.",
      "stylecast"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "stylecast 0.1.0");
  stylecast::tools::add_bvh_commands(app);
  for (const auto& c : kMlCommands) app.add_subcommand(c.name, c.description);  // help only: run above
  stylecast::tools::add_topic_commands(app);
  stylecast::tools::add_score_command(app);
  stylecast::tools::add_launch_commands(app);
  stylecast::tools::add_render_commands(app);
  stylecast::tools::add_keygen_command(app);
  stylecast::tools::add_proxy_command(app);
  stylecast::tools::add_bag_commands(app);
  stylecast::tools::add_view_command(app);
  return stylecast::tools::run_app(app, argc, argv);
}
