#pragma once
// Scenarios: subjects to replay and style switches at given times, from a YAML file
// (format: docs/scenario.md), and the --style-demo argument, which is a one-event scenario.
//
// Parsing checks the structure (keys, types, ranges) and names the file and line of every
// error; it reads no take. Paths are resolved against the scenario file's directory here,
// and files are read when the simulator starts (its errors then name the file and the
// scenario line that refers to it).
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "replay.hpp"

namespace stylecast::sim {

/// A style demonstration: frames [from, to) of a take file (to = -1: to its end).
struct DemoSource {
  std::filesystem::path path;
  int from = 0;
  int to = -1;
  /// StyleDemo.style_name; empty: the file's stem.
  std::string name;
};

/// What a style event asks of the node (the StyleDemo request kinds).
enum class StyleAction { kDemonstration, kPreset, kClear };

/// A style switch for one subject at stream time at_s (seconds of motion from the start, so
/// --rate 2 reaches it after at_s / 2 wall-clock seconds).
struct StyleEvent {
  double at_s = 0.0;
  std::string subject;
  StyleAction action = StyleAction::kClear;
  DemoSource demo;     ///< kDemonstration
  std::string preset;  ///< kPreset: StyleDemo.preset (also its style_name)
  /// Where the event was written, "scenario.yaml:12" or "--style-demo", for messages.
  std::string origin;
};

struct Scenario {
  std::vector<SubjectConfig> subjects;
  /// In time order (events at the same time keep their file order).
  std::vector<StyleEvent> events;
};

/// Parses scenario YAML. `source` names the text in errors (the file path); relative paths
/// resolve against `base_dir`. `clip_options` are the defaults for the subjects' takes.
/// Throws InputError "source:line: message" for malformed YAML, unknown or missing keys,
/// values of the wrong type or range, and invalid subject names.
Scenario parse_scenario(std::string_view text, const std::string& source, const std::filesystem::path& base_dir,
                        const ClipOptions& clip_options = {});

/// Reads and parses a scenario file; paths in it are relative to its directory.
Scenario load_scenario(const std::filesystem::path& path, const ClipOptions& clip_options = {});

/// --style-demo [SUBJECT=]FILE[:FROM:TO]
struct DemoArgument {
  std::optional<std::string> subject;  ///< absent: the only subject
  DemoSource demo;
};

/// Parses a --style-demo value. FROM:TO is recognised when both are integers after the last
/// two colons; SUBJECT= when the text before the first '=' is a valid subject name.
/// Throws InputError (source "--style-demo") for an empty file or a negative or empty range.
DemoArgument parse_demo_argument(std::string_view text);

}  // namespace stylecast::sim
