#pragma once
// Shared between the transport's source files; not installed.
#include <algorithm>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/transport/codec.hpp"

namespace stylecast::transport::internal {

/// The kinematic skeleton a message describes, without any checks: for the hash, or after
/// check_skeleton_body.
kinematics::Skeleton skeleton_from_msg_unchecked(const msgs::Skeleton& msg);

/// The content checks of validate() without the header, for converters, whose input is
/// often built in code and not stamped yet.
std::optional<DecodeFailure> check_pose_frame_body(const msgs::PoseFrame& msg);
std::optional<DecodeFailure> check_skeleton_body(const msgs::Skeleton& msg);
/// frames and joint_positions of a window (not header, model_id, style).
std::optional<DecodeFailure> check_window_poses(const msgs::PredictedWindow& msg);

/// printf into a std::string, for the fixed-layout text lines of echo and hz (at most 511 chars).
inline std::string printf_string(const char* format, ...) __attribute__((format(printf, 1, 2)));
inline std::string printf_string(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  if (n < 0) return {};
  return std::string(buffer, std::min<std::size_t>(static_cast<std::size_t>(n), sizeof buffer - 1));
}
inline unsigned long long ull(std::uint64_t value) { return static_cast<unsigned long long>(value); }

}  // namespace stylecast::transport::internal
