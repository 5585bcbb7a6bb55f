#include "stylecast/runtime/inputs.hpp"

#include <utility>

namespace stylecast::runtime {

namespace {

// The log keys: status.proto's names without their REJECT_REASON_ prefix, lower-cased.
constexpr std::pair<RejectReason, std::string_view> kReasonNames[] = {
    {RejectReason::kUnspecified, "unspecified"},
    {RejectReason::kFrameCount, "frame_count"},
    {RejectReason::kBadTopic, "bad_topic"},
    {RejectReason::kUnknownType, "unknown_type"},
    {RejectReason::kWrongType, "wrong_type"},
    {RejectReason::kOversize, "oversize"},
    {RejectReason::kUnparsable, "unparsable"},
    {RejectReason::kMissingField, "missing_field"},
    {RejectReason::kSizeMismatch, "size_mismatch"},
    {RejectReason::kNonFinite, "non_finite"},
    {RejectReason::kOutOfRange, "out_of_range"},
    {RejectReason::kInconsistent, "inconsistent"},
    {RejectReason::kUnknownSkeleton, "unknown_skeleton"},
    {RejectReason::kOutOfOrder, "out_of_order"},
    {RejectReason::kUnknownPreset, "unknown_preset"},
    {RejectReason::kSkeletonMismatch, "skeleton_mismatch"},
    {RejectReason::kDuplicate, "duplicate"},
    {RejectReason::kDemoTooShort, "demo_too_short"},
    {RejectReason::kDemoSkeleton, "demo_skeleton"},
    {RejectReason::kSubjectLimit, "subject_limit"},
};

}  // namespace

std::string_view to_string(RejectReason reason) {
  for (const auto& [r, name] : kReasonNames)
    if (r == reason) return name;
  return "unspecified";
}

std::string_view to_string(StyleSource source) {
  switch (source) {
    case StyleSource::kUnspecified: return "STYLE_SOURCE_UNSPECIFIED";
    case StyleSource::kHistory: return "STYLE_SOURCE_HISTORY";
    case StyleSource::kDemonstration: return "STYLE_SOURCE_DEMONSTRATION";
    case StyleSource::kPreset: return "STYLE_SOURCE_PRESET";
  }
  return "STYLE_SOURCE_UNSPECIFIED";
}

}  // namespace stylecast::runtime
