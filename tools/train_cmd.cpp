// stylecast train --config FILE.yaml [--out DIR] [--resume]
// stylecast train-classifier --data DIR --out DIR
#include <cmath>
#include <iostream>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/train/classifier_training.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::tools {

void add_train_commands(CLI::App& app) {
  auto* cmd = app.add_subcommand("train",
                                 "Train a motion model (behavior encoder + policy) from a YAML configuration.\n"
                                 "Writes the best model by validation loss (model.json, weights.pt) and\n"
                                 "train_log.csv to --out; Ctrl-C saves a checkpoint, --resume continues it.\n"
                                 "With --world-size N, N processes (--rank 0 .. N-1, one --master) train one\n"
                                 "model together: gradients averaged over them (Gloo); rank 0 validates,\n"
                                 "checkpoints and writes the model.\n"
                                 "Exit codes: 0 finished or stopped at max_minutes, 1 bad input or a rank lost,\n"
                                 "130 Ctrl-C (on any rank).");
  struct Args {
    std::string config, out;
    bool resume = false;
    int steps = 0, threads = 0;
    double max_minutes = -1;
    train::DistributedOptions distributed;
    double dist_timeout_s = 120;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--config", args->config, "YAML configuration (see configs/README.md)")->required();
  cmd->add_option("--out", args->out, "output model directory (default: out/<config name>)");
  cmd->add_flag("--resume", args->resume, "continue from the checkpoint (train.checkpoint_dir or OUT/checkpoint)");
  cmd->add_option("--steps", args->steps, "override train.steps");
  cmd->add_option("--threads", args->threads, "override train.threads");
  cmd->add_option("--max-minutes", args->max_minutes, "override train.max_minutes");
  const std::string parallel = "Data parallel (README: Scaling out)";
  cmd->add_option("--world-size", args->distributed.world_size,
                  "processes training together, each on 1/N of every batch (default 1)")
      ->check(CLI::Range(1, 1024))
      ->group(parallel);
  cmd->add_option("--rank", args->distributed.rank, "this process's rank, 0 .. N-1; rank 0 writes the model")
      ->check(CLI::NonNegativeNumber)
      ->group(parallel);
  cmd->add_option("--master", args->distributed.master,
                  "HOST:PORT where rank 0 serves the rendezvous (default 127.0.0.1:29500)")
      ->group(parallel);
  cmd->add_option("--dist-timeout", args->dist_timeout_s,
                  "seconds to wait for the other ranks, at the start and in any one exchange (default 120)")
      ->check(CLI::PositiveNumber)
      ->group(parallel);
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
    options.distributed = args->distributed;
    options.distributed.timeout = std::chrono::seconds(static_cast<long>(std::ceil(args->dist_timeout_s)));
    const auto result = train::train(config, data, out, options);
    if (result.stop_reason.rfind("interrupted", 0) == 0 || result.stop_reason == "stopped by another rank")
      throw ExitRequest{130};
  });

  auto* cls = app.add_subcommand(
      "train-classifier",
      "Train the style classifier of `stylecast eval style` (PROTOCOLS.md §2) on real clips of the\n"
      "training split, labelled by file name; prints its test-split accuracy and confusion matrix.\n"
      "Writes classifier.json, weights.pt and train_log.csv to --out.");
  auto c = std::make_shared<train::ClassifierConfig>();
  cls->add_option("--data", c->data_dir, "directory of labelled BVH takes")->required();
  auto out = std::make_shared<std::string>();
  cls->add_option("--out", *out, "output directory")->required();
  cls->add_option("--pattern", c->pattern, "file-name pattern of the labels")->capture_default_str();
  cls->add_option("--label", c->label, "the pattern field to name")->capture_default_str();
  cls->add_option("--clip-frames", c->clip_frames, "clip length (frames)")->capture_default_str()->check(stylecast::cli::in_range(8, 100000));
  cls->add_option("--channels", c->channels, "convolution channels")->capture_default_str()->check(stylecast::cli::positive());
  cls->add_option("--steps", c->steps, "optimiser steps")->capture_default_str()->check(stylecast::cli::positive());
  cls->add_option("--batch", c->batch, "clips per step")->capture_default_str()->check(stylecast::cli::positive());
  cls->add_option("--lr", c->lr, "learning rate (cosine decay)")->capture_default_str();
  cls->add_option("--seed", c->seed, "random seed")->capture_default_str();
  cls->add_option("--threads", c->threads, "libtorch threads")->capture_default_str()->check(stylecast::cli::positive());
  cls->add_option("--max-minutes", c->max_minutes, "wall-time limit (0: none)")->capture_default_str();
  cls->callback([c, out] {
    std::cerr << "loading data (" << c->data_dir.string() << ")...\n";
    train::train_classifier(*c, *out, &std::cerr);
  });
}

}  // namespace stylecast::tools
