#include "stylecast/kinematics/skeleton.hpp"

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
  // FNV-1a: stable across runs, platforms and compilers, unlike std::hash.
  std::uint64_t h = 1469598103934665603ull;
  auto mix_bytes = [&h](const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      h ^= p[i];
      h *= 1099511628211ull;
    }
  };
  auto mix_int = [&](std::int64_t v) {
    for (int b = 0; b < 8; ++b) {
      const unsigned char byte = static_cast<unsigned char>((static_cast<std::uint64_t>(v) >> (8 * b)) & 0xff);
      mix_bytes(&byte, 1);
    }
  };
  for (int j = 0; j < joint_count(); ++j) {
    mix_bytes(joint_names[j].data(), joint_names[j].size());
    mix_int(-7);  // separator, so "ab","c" differs from "a","bc"
    mix_int(parents[j]);
    for (int a = 0; a < 3; ++a) mix_int(static_cast<std::int64_t>(std::llround(offsets[j][a] * 1e4)));
  }
  return h;
}

}  // namespace stylecast::kinematics
