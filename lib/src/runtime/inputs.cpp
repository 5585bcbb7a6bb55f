#include "stylecast/runtime/inputs.hpp"

namespace stylecast::runtime {

std::string_view to_string(RejectReason reason) {
  switch (reason) {
    case RejectReason::kUnspecified: return "unspecified";
    case RejectReason::kFrameCount: return "frame_count";
    case RejectReason::kBadTopic: return "bad_topic";
    case RejectReason::kUnknownType: return "unknown_type";
    case RejectReason::kWrongType: return "wrong_type";
    case RejectReason::kOversize: return "oversize";
    case RejectReason::kUnparsable: return "unparsable";
    case RejectReason::kMissingField: return "missing_field";
    case RejectReason::kSizeMismatch: return "size_mismatch";
    case RejectReason::kNonFinite: return "non_finite";
    case RejectReason::kOutOfRange: return "out_of_range";
    case RejectReason::kInconsistent: return "inconsistent";
    case RejectReason::kUnknownSkeleton: return "unknown_skeleton";
    case RejectReason::kOutOfOrder: return "out_of_order";
    case RejectReason::kUnknownPreset: return "unknown_preset";
    case RejectReason::kSkeletonMismatch: return "skeleton_mismatch";
    case RejectReason::kDuplicate: return "duplicate";
    case RejectReason::kDemoTooShort: return "demo_too_short";
    case RejectReason::kDemoSkeleton: return "demo_skeleton";
    case RejectReason::kSubjectLimit: return "subject_limit";
  }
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
