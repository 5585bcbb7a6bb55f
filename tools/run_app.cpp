#include <iostream>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::tools {

int run_app(CLI::App& app, int argc, char** argv) {
  const std::string name = app.get_name().empty() ? "stylecast" : app.get_name();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return cli::report(app, e, name);  // --help: 0; usage errors: one line, 2
  } catch (const InputError& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 1;
  } catch (const ExitRequest& e) {
    return e.code;
  } catch (const std::exception& e) {
    std::cerr << name << ": error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace stylecast::tools
