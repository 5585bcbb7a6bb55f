// libFuzzer target: the launch-file reader (launch/launch_file.hpp), YAML parsing and
// variable expansion included. Input: launch-file YAML.
// Contract: every malformed file throws InputError (naming the file and line) before
// anything is started. For a file it accepts, the process names are valid and unique.
// Nothing here touches the network or writes files: endpoints come from a counter,
// ${env:NAME} from a fixed table, and ${expanded:} has no scratch directory (so it is an
// error, as the reader promises).
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>

#include "fuzz_support.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/launch/launch_file.hpp"

namespace launch = stylecast::launch;
using stylecast::fuzz::contract_broken;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  int next_port = 40000;
  launch::LaunchContext context;
  context.data_root = "/nonexistent/shared/data";
  context.bin_dir = "/nonexistent/build/bin";
  context.allocate_endpoint = [&next_port] { return "tcp://127.0.0.1:" + std::to_string(next_port++); };
  context.getenv = [](const std::string& name) -> std::optional<std::string> {
    if (name == "HOME") return std::string("/home/fuzz");
    if (name == "EMPTY") return std::string();
    return std::nullopt;
  };
  launch::Expander expander(context, "/nonexistent/launch");
  launch::LaunchFile file;
  try {
    file = launch::parse_launch_file(stylecast::fuzz::as_text(data, size), "/nonexistent/launch/fuzz.yaml", expander);
  } catch (const stylecast::InputError&) {
    return 0;
  } catch (const std::exception& e) {
    contract_broken("fuzz_launch", std::string("parse_launch_file threw a non-InputError: ") + e.what());
  }
  std::set<std::string> names;
  for (const launch::ProcessSpec& process : file.processes) {
    if (!launch::is_valid_process_name(process.name) || !names.insert(process.name).second)
      contract_broken("fuzz_launch", "accepted an invalid or duplicate process name '" + process.name + "'");
    if (process.executable.empty()) contract_broken("fuzz_launch", "accepted an empty 'exec'");
  }
  if (file.processes.empty()) contract_broken("fuzz_launch", "accepted a launch file without processes");
  return 0;
}
