// libFuzzer target: the two YAML configuration readers, on every input:
//   - stylecast-node's --config file (node/config.cpp, load_config_file);
//   - the trainer's configuration (lib/src/train/config.cpp, train::load_config).
// Input: YAML text, written to a scratch file because both readers take a path.
// Contract of both: a bad file throws InputError naming the file; nothing else escapes.
// Each reader rejects the other's keys quickly, so one corpus serves both.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "config.hpp"
#include "fuzz_support.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/train/trainer.hpp"

using stylecast::fuzz::contract_broken;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = stylecast::fuzz::ScratchDir::get() / "config.yaml";
  stylecast::fuzz::write_file(path, stylecast::fuzz::as_text(data, size));
  try {
    (void)stylecast::node::load_config_file(path.string(), stylecast::node::NodeConfig{});
  } catch (const stylecast::InputError&) {
  } catch (const std::exception& e) {
    contract_broken("fuzz_config", std::string("node load_config_file threw a non-InputError: ") + e.what());
  }
  try {
    (void)stylecast::train::load_config(path);
  } catch (const stylecast::InputError&) {
  } catch (const std::exception& e) {
    contract_broken("fuzz_config", std::string("train::load_config threw a non-InputError: ") + e.what());
  }
  return 0;
}
