// stylecast model export DIR...: writes weights.bin (the format the node reads without
// libtorch, model/parameters.hpp) beside weights.pt, for model directories trained before
// `stylecast train` wrote both; then reads it back and checks it against weights.pt.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"

namespace stylecast::tools {
namespace {

struct ExportOptions {
  std::vector<std::string> dirs;
  bool quiet = false;
};

void run_export(const ExportOptions& opt) {
  for (const auto& dir : opt.dirs) {
    const auto model = model::MotionModel::load(dir);
    const auto shapes = model::parameter_shapes(model.info());
    const auto parameters = model.parameters();
    const std::filesystem::path bin = std::filesystem::path(dir) / "weights.bin";
    model::write_weights_file(bin, parameters, shapes);
    // Read back through the node's reader: what it will see equals libtorch's weights bit for bit.
    const auto back = model::load_model_parameters(dir).parameters;
    for (const auto& s : shapes)
      if (back.at(s.name) != parameters.at(s.name))
        throw InputError(bin.string(), "parameter " + s.name + " reads back different from weights.pt");
    if (!opt.quiet)
      std::cout << "wrote " << bin.string() << " (" << shapes.size() << " tensors, " << std::filesystem::file_size(bin)
                << " bytes, equal to weights.pt)\n";
  }
}

}  // namespace

void add_model_commands(CLI::App& app) {
  CLI::App* model = app.add_subcommand("model", "Model directories: export the weights for the node");
  model->require_subcommand(1);
  auto opt = std::make_shared<ExportOptions>();
  CLI::App* exp = model->add_subcommand(
      "export", "Write DIR/weights.bin from DIR/weights.pt: the weights the node reads without libtorch");
  exp->add_option("dirs", opt->dirs, "Model directories (model.json + weights.pt)")->type_name("DIR")->required();
  exp->add_flag("-q,--quiet", opt->quiet, "Print nothing");
  exp->footer(
      "`stylecast train` writes weights.bin itself; this is for models trained before it did.\n"
      "The format is in docs/MODEL.md (\"weights.bin\") and lib/include/stylecast/model/parameters.hpp.\n"
      "Exit codes: 0 written, 1 a model cannot be read or weights.bin cannot be written, 2 bad command line.");
  exp->callback([opt] { run_export(*opt); });
}

}  // namespace stylecast::tools
