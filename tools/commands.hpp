#pragma once
// Each command family adds its subcommands to the `stylecast` app.
#include <CLI/CLI.hpp>

namespace stylecast::tools {

/// Thrown by a command to exit with a specific code after printing its message.
struct ExitRequest {
  int code;
};

/// Parses and runs `app`: exit code 0, 1 for an input or run-time error (one line on stderr), 2
/// for a bad command line; --help prints and returns 0.
int run_app(CLI::App& app, int argc, char** argv);

// In stylecast (main.cpp, no libtorch):
void add_bvh_commands(CLI::App& app);   // stylecast bvh info|convert
void add_topic_commands(CLI::App& app);    // stylecast topic list|echo|hz ENDPOINT [TOPIC...]
void add_score_command(CLI::App& app);     // stylecast topic score --sub EP ... (after add_topic_commands)
void add_launch_commands(CLI::App& app);   // stylecast launch FILE.yaml [--duration S]
void add_render_commands(CLI::App& app);   // stylecast render --bvh FILE ... --out FILE.png
void add_keygen_command(CLI::App& app);    // stylecast keygen --out DIR --name NAME
void add_proxy_command(CLI::App& app);     // stylecast proxy --sub EP ... --pub EP
void add_bag_commands(CLI::App& app);      // stylecast bag record|info|play
void add_view_command(CLI::App& app);      // stylecast view --sub EP ... --port 8765

// In stylecast-ml (ml_main.cpp, libtorch), run by stylecast for these commands:
void add_eval_commands(CLI::App& app);  // stylecast eval h36m ...
void add_eval_bvh_command(CLI::App& app);  // stylecast eval bvh DIR|FILE... --model DIR (after add_eval_commands)
void add_train_commands(CLI::App& app);    // stylecast train --config FILE.yaml, train-classifier
void add_predict_commands(CLI::App& app);  // stylecast predict --model DIR --context FILE ...
void add_style_eval_commands(CLI::App& app);  // stylecast eval style (after add_eval_commands)
void add_eval_spread_command(CLI::App& app);  // stylecast eval spread (after add_eval_commands)
void add_model_commands(CLI::App& app);    // stylecast model export DIR...

}  // namespace stylecast::tools
