#include "stylecast/data/takes.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/common/fnv1a.hpp"

namespace stylecast::data {

TakeNamePattern::TakeNamePattern(std::string_view pattern) : text_(pattern) {
  std::size_t pos = 0;
  while (pos < pattern.size()) {
    const std::size_t open = pattern.find('{', pos);
    if (open != pos) {
      const std::size_t end = (open == std::string_view::npos) ? pattern.size() : open;
      const std::string_view literal = pattern.substr(pos, end - pos);
      if (literal.find('}') != std::string_view::npos)
        throw InputError("pattern", "'}' without '{' in " + text_);
      parts_.push_back({false, std::string(literal)});
      pos = end;
      continue;
    }
    const std::size_t close = pattern.find('}', open);
    if (close == std::string_view::npos) throw InputError("pattern", "unclosed '{' in " + text_);
    std::string field(pattern.substr(open + 1, close - open - 1));
    if (field.empty() || field.find('{') != std::string::npos)
      throw InputError("pattern", "bad placeholder in " + text_);
    if (std::find(fields_.begin(), fields_.end(), field) != fields_.end())
      throw InputError("pattern", "field {" + field + "} appears twice in " + text_);
    if (!parts_.empty() && parts_.back().placeholder)
      throw InputError("pattern", "placeholders need literal text between them in " + text_);
    fields_.push_back(field);
    parts_.push_back({true, std::move(field)});
    pos = close + 1;
  }
}

std::optional<TakeLabels> TakeNamePattern::match(std::string_view name) const {
  TakeLabels labels;
  std::size_t pos = 0;
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    const Part& part = parts_[i];
    if (!part.placeholder) {
      if (name.substr(pos, part.text.size()) != part.text) return std::nullopt;
      pos += part.text.size();
      continue;
    }
    // Up to the first occurrence of the next literal's first character: no backtracking,
    // so the labels of a name are never a matter of search order.
    std::size_t end = name.size();
    if (i + 1 < parts_.size()) {
      end = name.find(parts_[i + 1].text.front(), pos);
      if (end == std::string_view::npos) return std::nullopt;
    }
    if (end == pos) return std::nullopt;
    labels[part.text] = std::string(name.substr(pos, end - pos));
    pos = end;
  }
  if (pos != name.size()) return std::nullopt;
  return labels;
}

std::string Take::label(const std::string& field) const {
  const auto it = labels.find(field);
  return it == labels.end() ? std::string() : it->second;
}

std::vector<Take> list_takes(const std::filesystem::path& dir, std::string_view pattern_text) {
  const TakeNamePattern pattern(pattern_text);
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) throw InputError(dir.string(), "no such directory");
  std::vector<Take> takes;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    std::string extension = it->path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (extension != ".bvh") continue;
    Take take;
    take.path = it->path();
    take.file_name = it->path().filename().string();
    if (auto labels = pattern.match(take.file_name)) take.labels = std::move(*labels);
    takes.push_back(std::move(take));
  }
  if (ec) throw InputError(dir.string(), "cannot list: " + ec.message());
  std::sort(takes.begin(), takes.end(), [](const Take& a, const Take& b) { return a.file_name < b.file_name; });
  return takes;
}

TakeSplit split_takes(const std::vector<Take>& takes, const TakeSplitOptions& options) {
  if (!(options.test_fraction >= 0.0 && options.test_fraction <= 1.0))
    throw std::invalid_argument("split_takes: test_fraction must be in [0, 1]");
  std::map<std::vector<std::string>, std::vector<std::size_t>> groups;
  std::vector<bool> is_test(takes.size(), false);
  for (std::size_t i = 0; i < takes.size(); ++i) {
    std::vector<std::string> key;
    for (const std::string& field : options.group_by) {
      const auto it = takes[i].labels.find(field);
      if (it == takes[i].labels.end()) break;
      key.push_back(it->second);
    }
    if (!options.group_by.empty() && key.size() == options.group_by.size()) {
      groups[key].push_back(i);
    } else {
      // 2^-64 scaling: the hash read as a fraction in [0, 1).
      const double u = static_cast<double>(fnv1a64(takes[i].file_name)) * 0x1p-64;
      is_test[i] = u < options.test_fraction;
    }
  }
  for (auto& [key, members] : groups) {
    std::sort(members.begin(), members.end(), [&](std::size_t a, std::size_t b) {
      const std::uint64_t ha = fnv1a64(takes[a].file_name), hb = fnv1a64(takes[b].file_name);
      return ha != hb ? ha < hb : takes[a].file_name < takes[b].file_name;
    });
    // The epsilon keeps 0.2 * 20 from rounding up to 5.
    const auto n_test = static_cast<std::size_t>(std::ceil(options.test_fraction * members.size() - 1e-9));
    for (std::size_t k = 0; k < n_test && k < members.size(); ++k) is_test[members[k]] = true;
  }
  std::vector<std::size_t> order(takes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return takes[a].file_name < takes[b].file_name; });
  TakeSplit split;
  for (std::size_t i : order) (is_test[i] ? split.test : split.train).push_back(takes[i]);
  return split;
}

bool is_validation_take(std::string_view file_name, double fraction) {
  const double u = static_cast<double>(fnv1a64(file_name, fnv1a64("validation:")) >> 11) / 9007199254740992.0;
  return u < fraction;
}

kinematics::PoseClip load_take(const Take& take) { return bvh::to_pose_clip(bvh::read_file(take.path)); }

}  // namespace stylecast::data
