#pragma once
// What every YAML reader of the project (node --config, trainer config, launch files, sim
// scenarios) does the same way: the line of a node for an InputError, and the check that a
// mapping's keys are plain names from a known list. Header-only so that only the readers,
// which already link yaml-cpp, see it.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstddef>
#include <initializer_list>
#include <string>

#include "stylecast/common/error.hpp"

namespace stylecast::yaml {

/// The 1-based line of a node, 0 when it has none (an undefined node).
inline std::size_t line_of(const YAML::Node& node) {
  return node.IsDefined() && node.Mark().line >= 0 ? static_cast<std::size_t>(node.Mark().line) + 1 : 0;
}

/// The 1-based line of a yaml-cpp parse error, 0 when it has none.
inline std::size_t error_line(const YAML::Exception& e) {
  return e.mark.line >= 0 ? static_cast<std::size_t>(e.mark.line) + 1 : 0;
}

/// A mapping key as text. YAML allows any node as a key ("? [a, b]: 1", "{a: b}: 1"); ours
/// are plain names, and yaml-cpp's as<std::string>() on anything else throws its own
/// BadConversion, which is not an InputError.
inline std::string key_name(const YAML::Node& key, const std::string& source) {
  if (!key.IsScalar())
    throw InputError(source, line_of(key), "a key must be a plain name (not empty, a list or a mapping)");
  return key.Scalar();
}

/// Throws an InputError naming source and line at the first key of `map` that is not a
/// plain name or not in `allowed`; `what` names the mapping in the message ("the scenario").
template <typename Names>
void check_keys(const YAML::Node& map, const Names& allowed, const std::string& what, const std::string& source) {
  for (const auto& entry : map) {
    const std::string key = key_name(entry.first, source);
    if (std::find(std::begin(allowed), std::end(allowed), key) == std::end(allowed)) {
      std::string list;
      for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + std::string(k);
      throw InputError(source, line_of(entry.first),
                       "unknown key '" + key + "' in " + what + " (expected one of: " + list + ")");
    }
  }
}

inline void check_keys(const YAML::Node& map, std::initializer_list<const char*> allowed, const std::string& what,
                       const std::string& source) {
  check_keys<std::initializer_list<const char*>>(map, allowed, what, source);
}

}  // namespace stylecast::yaml
