#include "scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <set>

#include "stylecast/common/error.hpp"
#include "stylecast/common/yaml_keys.hpp"
#include "stylecast/data/pose_text.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::sim {
namespace {

using yaml::line_of;

std::optional<int> parse_int(std::string_view text) {
  int value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || text.empty()) return std::nullopt;
  return value;
}

// Reads one scenario document; every error names the source and the line of the node.
class ScenarioReader {
 public:
  ScenarioReader(std::string source, std::filesystem::path base_dir, ClipOptions clip_options)
      : source_(std::move(source)), base_dir_(std::move(base_dir)), clip_options_(clip_options) {}

  Scenario read(const YAML::Node& root) {
    Scenario scenario;
    if (!root.IsDefined() || root.IsNull()) fail(root, "the scenario is empty (expected 'subjects' and/or 'events')");
    expect_map(root, "the scenario");
    check_keys(root, {"subjects", "events"}, "the scenario");
    if (const YAML::Node subjects = root["subjects"]) {
      expect_map(subjects, "'subjects'");
      for (const auto& entry : subjects) scenario.subjects.push_back(read_subject(entry.first, entry.second));
    }
    if (const YAML::Node events = root["events"]) {
      if (!events.IsSequence()) fail(events, "'events' must be a list of events");
      for (const YAML::Node& event : events) scenario.events.push_back(read_event(event));
      std::stable_sort(scenario.events.begin(), scenario.events.end(),
                       [](const StyleEvent& a, const StyleEvent& b) { return a.at_s < b.at_s; });
    }
    return scenario;
  }

 private:
  [[noreturn]] void fail(const YAML::Node& node, const std::string& message) const {
    throw InputError(source_, line_of(node), message);
  }

  std::string where(const YAML::Node& node) const { return source_ + ":" + std::to_string(line_of(node)); }

  void expect_map(const YAML::Node& node, const std::string& what) const {
    if (!node.IsMap()) fail(node, what + " must be a mapping of keys to values");
  }

  void check_keys(const YAML::Node& map, std::initializer_list<const char*> allowed, const std::string& what) const {
    yaml::check_keys(map, allowed, what, source_);
  }

  template <typename T>
  T scalar(const YAML::Node& node, const std::string& field, const char* expected) const {
    if (!node.IsScalar()) fail(node, field + " must be " + expected);
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      fail(node, field + " must be " + expected + ", not '" + node.Scalar() + "'");
    }
  }

  int non_negative_int(const YAML::Node& node, const std::string& field) const {
    const int value = scalar<int>(node, field, "an integer");
    if (value < 0) fail(node, field + " must be >= 0, not " + std::to_string(value));
    return value;
  }

  std::filesystem::path path(const YAML::Node& node, const std::string& field) const {
    const std::string text = scalar<std::string>(node, field, "a path");
    if (text.empty()) fail(node, field + " is empty");
    const std::filesystem::path p(text);
    return p.is_absolute() ? p : (base_dir_ / p).lexically_normal();
  }

  SubjectConfig read_subject(const YAML::Node& key, const YAML::Node& value) {
    SubjectConfig subject;
    subject.name = scalar<std::string>(key, "a subject name", "a name");
    if (!transport::is_valid_name(subject.name))
      fail(key, "subject name '" + subject.name + "': use 1-64 characters of [A-Za-z0-9_.-]");
    const std::string what = "subject '" + subject.name + "'";
    expect_map(value, what);
    check_keys(value, {"bvh", "h36m", "loop", "start_frame", "fps"}, what);
    subject.origin = where(key);
    subject.clip_options = clip_options_;
    const YAML::Node bvh = value["bvh"];
    const YAML::Node h36m = value["h36m"];
    if (bool(bvh) == bool(h36m)) fail(value, what + " needs exactly one of 'bvh' (file or directory) or 'h36m' (file)");
    subject.source = bvh ? path(bvh, "bvh") : path(h36m, "h36m");
    if (const YAML::Node loop = value["loop"]) subject.loop = scalar<bool>(loop, "loop", "true or false");
    if (const YAML::Node start = value["start_frame"]) subject.start_frame = non_negative_int(start, "start_frame");
    if (const YAML::Node fps = value["fps"]) {
      if (!h36m) fail(fps, "fps applies to h36m subjects only (a BVH file has its own frame time)");
      subject.clip_options.h36m_fps = scalar<int>(fps, "fps", "25 or 50");
      if (subject.clip_options.h36m_fps != 25 && subject.clip_options.h36m_fps != 50)
        fail(fps, "fps must be 25 (the benchmark's even frames) or 50 (every frame)");
    }
    return subject;
  }

  DemoSource read_demo(const YAML::Node& node) const {
    expect_map(node, "style_demo");
    check_keys(node, {"bvh", "h36m", "from", "to", "name"}, "style_demo");
    const YAML::Node bvh = node["bvh"];
    const YAML::Node h36m = node["h36m"];
    if (bool(bvh) == bool(h36m)) fail(node, "style_demo needs exactly one of 'bvh' or 'h36m' (a file)");
    DemoSource demo;
    demo.path = bvh ? path(bvh, "bvh") : path(h36m, "h36m");
    if (const YAML::Node from = node["from"]) demo.from = non_negative_int(from, "from");
    if (const YAML::Node to = node["to"]) {
      demo.to = non_negative_int(to, "to");
      if (demo.to <= demo.from)
        fail(to, "to (" + std::to_string(demo.to) + ") must be after from (" + std::to_string(demo.from) +
                     "): frames from..to, to exclusive");
    }
    if (const YAML::Node name = node["name"]) demo.name = read_style_name(name, "name");
    return demo;
  }

  std::string read_style_name(const YAML::Node& node, const std::string& field) const {
    std::string name = scalar<std::string>(node, field, "a style name");
    if (name.empty() || name.size() > transport::kMaxNameLength)
      fail(node, field + " must have 1-" + std::to_string(transport::kMaxNameLength) + " bytes");
    return name;
  }

  StyleEvent read_event(const YAML::Node& node) const {
    expect_map(node, "an event");
    check_keys(node, {"at", "subject", "style_demo", "style_preset", "style_clear"}, "an event");
    StyleEvent event;
    event.origin = where(node);
    const YAML::Node at = node["at"];
    if (!at) fail(node, "an event needs 'at' (seconds from the start)");
    event.at_s = scalar<double>(at, "at", "a time in seconds");
    if (!std::isfinite(event.at_s) || event.at_s < 0.0) fail(at, "at must be a time >= 0 s");
    const YAML::Node subject = node["subject"];
    if (!subject) fail(node, "an event needs 'subject'");
    event.subject = scalar<std::string>(subject, "subject", "a subject name");
    if (!transport::is_valid_name(event.subject))
      fail(subject, "subject '" + event.subject + "' is not a valid subject name");

    const YAML::Node demo = node["style_demo"];
    const YAML::Node preset = node["style_preset"];
    const YAML::Node clear = node["style_clear"];
    if (int(bool(demo)) + int(bool(preset)) + int(bool(clear)) != 1)
      fail(node, "an event needs exactly one of style_demo, style_preset, style_clear");
    if (demo) {
      event.action = StyleAction::kDemonstration;
      event.demo = read_demo(demo);
    } else if (preset) {
      event.action = StyleAction::kPreset;
      event.preset = read_style_name(preset, "style_preset");
    } else {
      if (!scalar<bool>(clear, "style_clear", "true")) fail(clear, "style_clear must be true (or leave it out)");
      event.action = StyleAction::kClear;
    }
    return event;
  }

  std::string source_;
  std::filesystem::path base_dir_;
  ClipOptions clip_options_;
};

}  // namespace

Scenario parse_scenario(std::string_view text, const std::string& source, const std::filesystem::path& base_dir,
                        const ClipOptions& clip_options) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::ParserException& e) {
    throw InputError(source, e.mark.line >= 0 ? static_cast<std::size_t>(e.mark.line) + 1 : 0, "YAML: " + e.msg);
  }
  try {
    return ScenarioReader(source, base_dir, clip_options).read(root);
  } catch (const YAML::Exception& e) {
    // Anything the reader did not anticipate still gets a place.
    throw InputError(source, e.mark.line >= 0 ? static_cast<std::size_t>(e.mark.line) + 1 : 0, e.msg);
  }
}

Scenario load_scenario(const std::filesystem::path& path, const ClipOptions& clip_options) {
  const std::string text = data::read_file_bytes(path);
  return parse_scenario(text, path.string(), path.parent_path(), clip_options);
}

DemoArgument parse_demo_argument(std::string_view text) {
  DemoArgument argument;
  std::string_view rest = text;
  if (const std::size_t eq = rest.find('='); eq != std::string_view::npos && eq > 0) {
    const std::string_view prefix = rest.substr(0, eq);
    if (transport::is_valid_name(prefix) && prefix.find('/') == std::string_view::npos) {
      argument.subject = std::string(prefix);
      rest = rest.substr(eq + 1);
    }
  }
  const std::size_t last = rest.rfind(':');
  if (last != std::string_view::npos && last > 0) {
    const std::size_t middle = rest.rfind(':', last - 1);
    if (middle != std::string_view::npos) {
      const auto from = parse_int(rest.substr(middle + 1, last - middle - 1));
      const auto to = parse_int(rest.substr(last + 1));
      if (from && to) {
        if (*from < 0 || *to <= *from)
          throw InputError("--style-demo", "'" + std::string(text) + "': frames FROM:TO need 0 <= FROM < TO");
        argument.demo.from = *from;
        argument.demo.to = *to;
        rest = rest.substr(0, middle);
      }
    }
  }
  if (rest.empty()) throw InputError("--style-demo", "'" + std::string(text) + "': no file given");
  argument.demo.path = std::string(rest);
  return argument;
}

}  // namespace stylecast::sim
