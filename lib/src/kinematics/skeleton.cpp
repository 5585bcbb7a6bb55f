#include "stylecast/kinematics/skeleton.hpp"

#include "stylecast/common/fnv1a.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace stylecast::kinematics {

int Skeleton::find(const std::string& name) const {
  for (int j = 0; j < joint_count(); ++j)
    if (joint_names[j] == name) return j;
  return -1;
}

void Skeleton::validate() const {
  const std::size_t n = joint_names.size();
  if (parents.size() != n || offsets.size() != n || end_sites.size() != n || rotation_orders.size() != n)
    throw std::invalid_argument("skeleton: per-joint arrays differ in size");
  if (n == 0) throw std::invalid_argument("skeleton: no joints");
  if (parents[0] != -1) throw std::invalid_argument("skeleton: joint 0 must be the root");
  for (std::size_t j = 1; j < n; ++j)
    if (parents[j] < 0 || parents[j] >= static_cast<int>(j))
      throw std::invalid_argument("skeleton: joints are not in topological order at " + joint_names[j]);
  if (translation_joint < 0 || translation_joint >= static_cast<int>(n))
    throw std::invalid_argument("skeleton: translation joint out of range");
  if (up_axis < 0 || up_axis > 2) throw std::invalid_argument("skeleton: up axis must be 0, 1 or 2");
}

std::uint64_t Skeleton::stable_id() const {
  // FNV-1a: stable across runs, platforms and compilers, unlike std::hash. The start value is
  // fixed for ever (ids are persisted in model.json and compared on the wire), not the usual
  // FNV offset basis: changing it would orphan every shipped model.
  std::uint64_t h = 1469598103934665603ull;
  auto mix_int = [&h](std::int64_t v) {
    char bytes[8];
    for (int b = 0; b < 8; ++b) bytes[b] = static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * b)) & 0xff);
    h = fnv1a64(std::string_view(bytes, 8), h);
  };
  for (int j = 0; j < joint_count(); ++j) {
    h = fnv1a64(joint_names[j], h);
    mix_int(-7);  // separator, so "ab","c" differs from "a","bc"
    mix_int(parents[j]);
    for (int a = 0; a < 3; ++a) mix_int(static_cast<std::int64_t>(std::llround(offsets[j][a] * 1e4)));
  }
  return h;
}

std::vector<int> Skeleton::moving_joints() const {
  std::vector<bool> below(joint_names.size(), false);
  std::vector<int> joints;
  for (int j = 0; j < joint_count(); ++j) {
    below[j] = j == translation_joint || (parents[j] >= 0 && below[parents[j]]);
    if (below[j]) joints.push_back(j);
  }
  return joints;
}

double millimetres_per_unit(std::string_view length_unit) {
  if (length_unit == "mm") return 1.0;
  if (length_unit == "cm") return 10.0;
  if (length_unit == "m") return 1000.0;
  if (length_unit == "in") return 25.4;
  throw std::invalid_argument("unknown length unit '" + std::string(length_unit) + "' (expected mm, cm, m or in)");
}

}  // namespace stylecast::kinematics
