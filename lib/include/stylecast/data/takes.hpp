#pragma once
// A directory of BVH takes (one motion a file), e.g. ../shared/data/bandai2: listing,
// labels parsed from file names, a reproducible train/test split by take, lazy loading.
//
// Labels are for evaluation and for stratifying the split only (PROTOCOLS.md §2: style
// labels never reach the generator's training).
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::data {

/// Labels of a take: placeholder name -> value, e.g. {content: "walk", style: "elderly", take: "003"}.
using TakeLabels = std::map<std::string, std::string>;

/// Bandai-Namco-Research-Motiondataset-2 names: dataset-2_{content}_{style}_{take}.bvh.
inline constexpr std::string_view kBandaiTakePattern = "dataset-2_{content}_{style}_{take}.bvh";

/// A file-name pattern: literal text with {field} placeholders, matched against the whole
/// file name. A placeholder matches one or more characters up to the first occurrence of
/// the character that follows it in the pattern (the rest of the name when it is last), so
/// "{content}_{style}" reads "walk-turn-left_normal" as content "walk-turn-left".
class TakeNamePattern {
 public:
  /// @throws InputError (source "pattern") for an unclosed or empty brace, a repeated field
  ///         name, or two placeholders with no literal text between them.
  explicit TakeNamePattern(std::string_view pattern);

  /// The labels when `file_name` matches, nullopt otherwise.
  std::optional<TakeLabels> match(std::string_view file_name) const;
  /// Field names in pattern order.
  const std::vector<std::string>& fields() const { return fields_; }
  const std::string& text() const { return text_; }

 private:
  struct Part {
    bool placeholder = false;
    std::string text;  // literal text, or the field name
  };
  std::string text_;
  std::vector<Part> parts_;
  std::vector<std::string> fields_;
};

/// One take of a directory. Nothing is read until load_take.
struct Take {
  std::filesystem::path path;
  std::string file_name;  // path.filename(), the split's hash key
  TakeLabels labels;      // empty when the name did not match the pattern

  bool labeled() const { return !labels.empty(); }
  /// The label `field`, or "" when absent.
  std::string label(const std::string& field) const;
};

/// Every *.bvh (case-insensitive extension) directly in `dir`, sorted by file name,
/// labelled by `pattern` (files that do not match are kept, unlabeled).
/// @throws InputError naming `dir` when it is not a readable directory, or a bad pattern.
std::vector<Take> list_takes(const std::filesystem::path& dir, std::string_view pattern = kBandaiTakePattern);

struct TakeSplitOptions {
  double test_fraction = 0.2;
  /// Labels that define a group; every group gets ceil(test_fraction * n) test takes.
  std::vector<std::string> group_by = {"content", "style"};
};

struct TakeSplit {
  std::vector<Take> train;  // sorted by file name
  std::vector<Take> test;   // sorted by file name
};

/// Reproducible split by take. Within each group (takes with all group_by labels, same
/// values) the takes are ordered by fnv1a64(file_name) and the first ceil(test_fraction * n)
/// go to test, so every group has test takes and the split depends only on file names.
/// Takes without those labels: test when fnv1a64(file_name) / 2^64 < test_fraction.
/// @throws std::invalid_argument unless 0 <= test_fraction <= 1.
TakeSplit split_takes(const std::vector<Take>& takes, const TakeSplitOptions& options = {});

/// Whether a take of the train split is one of the trainer's validation takes: a salted hash
/// of its file name below `fraction` (the test split took the lowest plain hashes of each
/// group). One rule for the trainer, the classifier and `eval spread`.
bool is_validation_take(std::string_view file_name, double fraction);

/// Reads the take's BVH file and converts it to canonical pose vectors.
/// @throws InputError naming the file when it cannot be read or parsed.
kinematics::PoseClip load_take(const Take& take);

}  // namespace stylecast::data
