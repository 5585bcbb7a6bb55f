#pragma once
// The node's wire edge: decoded messages (transport/codec.hpp) into the runtime's inputs
// (runtime/inputs.hpp), and the tracker's windows and figures into PredictedWindow and
// NodeStatus. The runtime itself never sees a generated message type; this file is the one
// place where the two vocabularies meet.
#include "stylecast/msgs/pose.pb.h"
#include "stylecast/msgs/prediction.pb.h"
#include "stylecast/msgs/skeleton.pb.h"
#include "stylecast/msgs/status.pb.h"
#include "stylecast/msgs/style.pb.h"
#include "stylecast/runtime/subject_tracker.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/convert.hpp"

namespace stylecast::node::wire {

using Clock = std::chrono::steady_clock;

runtime::SkeletonInput skeleton_input(const msgs::Skeleton& msg);
/// The frame's values decoded in its own joint count (the tracker checks them against the
/// subject's skeleton); a frame that cannot be decoded carries why.
runtime::PoseInput pose_input(const msgs::PoseFrame& msg);
runtime::StyleInput style_input(const msgs::StyleDemo& msg);
runtime::PeerStatus peer_status(const msgs::NodeStatus& msg);
runtime::Rejection rejection(const transport::DecodeFailure& failure);

/// Hands a decoded message to the tracker (predictions, which nodes do not consume, are ignored).
void feed(runtime::SubjectTracker& tracker, const transport::Envelope& envelope, Clock::time_point now);
/// A message the codec rejected: counted on its subject when the topic names one.
void feed(runtime::SubjectTracker& tracker, const transport::DecodeFailure& failure, Clock::time_point now);

msgs::RejectReason reject_reason(runtime::RejectReason reason);
msgs::StyleState style_state(const runtime::StyleInUse& style);
msgs::LatencyStats latency_stats(const runtime::LatencyStats& stats);
msgs::SubjectStatus subject_status(const runtime::SubjectSummary& summary);

/// The window as published: poses, joint positions, frame times, style and model (header
/// stamping and compute_latency are the publisher's).
msgs::PredictedWindow window(const runtime::ComputedWindow& computed, const transport::PositionFrame& positions = {});
/// The status of everything the tracker keeps (the header is the publisher's).
msgs::NodeStatus status(const runtime::SubjectTracker& tracker, Clock::time_point now);

}  // namespace stylecast::node::wire
