// stylecast: format tools, evaluation, training, topics and launch in one front end.
#include <iostream>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "stylecast: style-conditioned human motion prediction for robots.\n"
      "Run 'stylecast COMMAND --help' for the options of each command.",
      "stylecast"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "stylecast 0.1.0");
  stylecast::tools::add_bvh_commands(app);
  stylecast::tools::add_eval_commands(app);
  stylecast::tools::add_train_commands(app);
  stylecast::tools::add_predict_commands(app);
  stylecast::tools::add_style_eval_commands(app);
  stylecast::tools::add_topic_commands(app);
  stylecast::tools::add_score_command(app);
  stylecast::tools::add_launch_commands(app);
  stylecast::tools::add_render_commands(app);
  stylecast::tools::add_keygen_command(app);
  stylecast::tools::add_proxy_command(app);
  stylecast::tools::add_model_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return stylecast::cli::report(app, e, "stylecast");  // --help: 0; usage errors: one line, 2
  } catch (const stylecast::InputError& e) {
    std::cerr << "stylecast: " << e.what() << "\n";
    return 1;
  } catch (const stylecast::tools::ExitRequest& e) {
    return e.code;
  } catch (const std::exception& e) {
    std::cerr << "stylecast: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
