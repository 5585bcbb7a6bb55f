#pragma once
// Valid, deterministic instances of every stylecast message, for the transport tests and the
// Python decode check (tests/integration/transport_sample_writer.cpp). python_decode.py
// checks some of these values: keep the two in step.
#include <cmath>
#include <cstdint>
#include <string>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::test {

inline constexpr const char* kSampleSubject = "S1";
inline constexpr const char* kSamplePublisher = "sample-writer";
inline constexpr double kSampleFrameTime = 1.0 / 30.0;

/// Hips -> Spine -> Head, Hips -> LeftLeg; centimetres, Y up.
inline kinematics::Skeleton sample_skeleton() {
  kinematics::Skeleton s;
  s.joint_names = {"Hips", "Spine", "Head", "LeftLeg"};
  s.parents = {-1, 0, 1, 0};
  s.offsets = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 10.5, 0), Eigen::Vector3d(0, 20.25, 1),
               Eigen::Vector3d(9, -5, 0)};
  s.end_sites = {std::nullopt, std::nullopt, Eigen::Vector3d(0, 8, 0), std::nullopt};
  s.rotation_orders = {kinematics::EulerOrder::kZXY, kinematics::EulerOrder::kZXY, kinematics::EulerOrder::kZXY,
                       kinematics::EulerOrder::kXYZ};
  s.translation_joint = 0;
  s.up_axis = 1;
  s.length_unit = "cm";
  return s;
}

/// A pose of sample_skeleton(): translation (10 + f, 90, -5), joint j rotated by
/// 0.1 (j + 1) + 0.01 f rad about a fixed tilted axis.
inline Eigen::VectorXd sample_pose(int joint_count, int f = 0) {
  Eigen::VectorXd pose(kinematics::pose_dim(joint_count));
  pose.segment<3>(0) = Eigen::Vector3d(10.0 + f, 90.0, -5.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  for (int j = 0; j < joint_count; ++j)
    pose.segment<3>(kinematics::rotation_index(j)) = axis * (0.1 * (j + 1) + 0.01 * f);
  return pose;
}

inline kinematics::PoseSequence sample_poses(int joint_count, int frames) {
  kinematics::PoseSequence poses(frames, kinematics::pose_dim(joint_count));
  for (int f = 0; f < frames; ++f) poses.row(f) = sample_pose(joint_count, f).transpose();
  return poses;
}

/// A fully set header with fixed times (2024-01-01T00:00:00Z + offsets).
inline msgs::Header sample_header(std::uint64_t sequence, const std::string& subject = kSampleSubject) {
  msgs::Header h;
  h.set_publisher_id(kSamplePublisher);
  h.set_sequence(sequence);
  h.mutable_capture_time()->set_seconds(1704067200);
  h.mutable_capture_time()->set_nanos(500'000'000);
  h.mutable_publish_time()->set_seconds(1704067200);
  h.mutable_publish_time()->set_nanos(502'000'000);
  h.set_subject_id(subject);
  return h;
}

inline msgs::Skeleton sample_skeleton_msg() {
  msgs::Skeleton m = transport::skeleton_to_msg(sample_skeleton(), kSampleFrameTime);
  *m.mutable_header() = sample_header(1);
  return m;
}

inline msgs::PoseFrame sample_pose_msg(std::uint64_t frame_index = 42) {
  const kinematics::Skeleton s = sample_skeleton();
  msgs::PoseFrame m =
      transport::pose_to_msg(transport::PoseLayout::of(s), sample_pose(s.joint_count()), frame_index);
  *m.mutable_header() = sample_header(7);
  return m;
}

inline msgs::StyleDemo sample_style_demo_clip() {
  const kinematics::Skeleton s = sample_skeleton();
  msgs::StyleDemo m;
  *m.mutable_header() = sample_header(2);
  m.set_style_name("proud");
  *m.mutable_demonstration() =
      transport::clip_to_msg(transport::PoseLayout::of(s), sample_poses(s.joint_count(), 5), kSampleFrameTime);
  return m;
}

inline msgs::StyleDemo sample_style_demo_preset() {
  msgs::StyleDemo m;
  *m.mutable_header() = sample_header(3);
  m.set_preset("elderly");
  return m;
}

inline msgs::StyleDemo sample_style_demo_clear() {
  msgs::StyleDemo m;
  *m.mutable_header() = sample_header(4);
  m.mutable_clear();
  return m;
}

inline msgs::PredictedWindow sample_window_msg() {
  const kinematics::Skeleton s = sample_skeleton();
  msgs::PredictedWindow m = transport::window_to_msg(s, sample_poses(s.joint_count(), 3), 43, kSampleFrameTime);
  *m.mutable_header() = sample_header(9);
  m.mutable_first_frame_time()->set_seconds(1704067200);
  m.mutable_first_frame_time()->set_nanos(533'333'333);
  m.set_model_id("test-model@0");
  m.mutable_style()->set_source(msgs::STYLE_SOURCE_PRESET);
  m.mutable_style()->set_name("elderly");
  m.mutable_style()->set_request_publisher_id(kSamplePublisher);
  m.mutable_style()->set_request_sequence(3);
  *m.mutable_compute_latency() = transport::to_duration(std::chrono::microseconds(3500));
  return m;
}

inline msgs::NodeStatus sample_status_msg() {
  msgs::NodeStatus m;
  *m.mutable_header() = sample_header(11, "");
  m.mutable_start_time()->set_seconds(1704067100);
  m.set_model_id("test-model@0");
  msgs::SubjectStatus* s = m.add_subjects();
  s->set_subject_id(kSampleSubject);
  s->set_frames_in(1200);
  s->set_windows_out(118);
  msgs::RejectCount* r = s->add_rejected();
  r->set_reason(msgs::REJECT_REASON_NON_FINITE);
  r->set_count(2);
  r->set_last_message("pose/S1 (stylecast.msgs.PoseFrame): rotations_wxyz[5] is nan");
  s->mutable_current_style()->set_source(msgs::STYLE_SOURCE_HISTORY);
  s->mutable_compute_latency()->set_sample_count(118);
  *s->mutable_compute_latency()->mutable_p50() = transport::to_duration(std::chrono::microseconds(3100));
  *s->mutable_compute_latency()->mutable_p99() = transport::to_duration(std::chrono::microseconds(6400));
  msgs::RejectCount* u = m.add_unattributed_rejected();
  u->set_reason(msgs::REJECT_REASON_BAD_TOPIC);
  u->set_count(1);
  *m.mutable_compute_latency() = s->compute_latency();
  return m;
}

}  // namespace stylecast::test
