// stylecast-ml: the commands of `stylecast` that run or train the networks with libtorch
// (train, train-classifier, eval, predict, model). `stylecast` runs this binary for them, with
// the same arguments, so the front end, the node and the simulator never load libtorch.
#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "stylecast (stylecast-ml): the commands that train, evaluate and run models with libtorch.\n"
      "Run 'stylecast COMMAND --help' for the options of each command.",
      "stylecast"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "stylecast 0.1.0");
  stylecast::tools::add_eval_commands(app);
  stylecast::tools::add_eval_bvh_command(app);
  stylecast::tools::add_train_commands(app);
  stylecast::tools::add_predict_commands(app);
  stylecast::tools::add_style_eval_commands(app);
  stylecast::tools::add_eval_spread_command(app);
  stylecast::tools::add_model_commands(app);
  return stylecast::tools::run_app(app, argc, argv);
}
