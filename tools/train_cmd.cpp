// stylecast train --config FILE.yaml [--out DIR] [--resume]
#include <iostream>

#include "commands.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::tools {

void add_train_commands(CLI::App& app) {
  auto* cmd = app.add_subcommand("train",
                                 "Train a motion model (behavior encoder + policy) from a YAML configuration.\n"
                                 "Writes the best model by validation loss (model.json, weights.pt) and\n"
                                 "train_log.csv to --out; Ctrl-C saves a checkpoint, --resume continues it.\n"
                                 "Exit codes: 0 finished or stopped at max_minutes, 1 bad input, 130 Ctrl-C.");
  struct Args {
    std::string config, out;
    bool resume = false;
    int steps = 0, threads = 0;
    double max_minutes = -1;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--config", args->config, "YAML configuration (see configs/README.md)")->required();
  cmd->add_option("--out", args->out, "output model directory (default: out/<config name>)");
  cmd->add_flag("--resume", args->resume, "continue from the checkpoint (train.checkpoint_dir or OUT/checkpoint)");
  cmd->add_option("--steps", args->steps, "override train.steps");
  cmd->add_option("--threads", args->threads, "override train.threads");
  cmd->add_option("--max-minutes", args->max_minutes, "override train.max_minutes");
  cmd->callback([args] {
    auto config = train::load_config(args->config);
    if (args->steps > 0) config.train.steps = args->steps;
    if (args->threads > 0) config.train.threads = args->threads;
    if (args->max_minutes >= 0) config.train.max_minutes = args->max_minutes;
    const std::filesystem::path out =
        args->out.empty() ? std::filesystem::path("out") / config.source.stem() : std::filesystem::path(args->out);
    std::cerr << "loading data (" << config.data.kind << ", " << config.data.dir.string() << ")...\n";
    const auto data = train::load_training_data(config);
    train::TrainOptions options;
    options.resume = args->resume;
    options.progress = &std::cerr;
    const auto result = train::train(config, data, out, options);
    if (result.stop_reason.rfind("interrupted", 0) == 0) throw ExitRequest{130};
  });
}

}  // namespace stylecast::tools
