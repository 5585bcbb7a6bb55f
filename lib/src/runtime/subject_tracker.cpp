#include "stylecast/runtime/subject_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/rotation.hpp"
#include "stylecast/runtime/spread.hpp"

namespace stylecast::runtime {
namespace {

std::string request_key(const Origin& o) { return o.publisher + "#" + std::to_string(o.sequence); }

std::string hex_id(std::uint64_t id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(id));
  return buf;
}


}  // namespace

// ---------------------------------------------------------------------------------------

SubjectTracker::SubjectTracker(const Predictor& predictor, TrackerOptions options, const StyleLibrary* library)
    : predictor_(predictor),
      options_(options),
      library_(library),
      frame_rules_{options.max_bridge_frames, options.restart_frames} {
  const int m = options_.window > 0 ? options_.window : predictor_.window();
  stride_ = options_.stride > 0 ? options_.stride : m;
  horizon_ = std::max(m, options_.horizon);
  keep_frames_ = static_cast<std::size_t>(std::max(predictor_.history(), predictor_.demo_length()));
  // A cut in a resampled stream: the root moving further in one stream frame than the body
  // reaches from it at rest (about 1 m for a person: 60 m/s at 60 fps), in the model's unit.
  const kinematics::Skeleton& body = predictor_.skeleton();
  const kinematics::JointPositions rest =
      kinematics::forward_kinematics(body, Eigen::VectorXd::Zero(kinematics::pose_dim(body.joint_count())));
  const double reach = rest.rows() > 1 ? (rest.rowwise() - rest.row(0)).rowwise().norm().maxCoeff() : 0.0;
  cut_distance_ = reach > 0 ? reach : std::numeric_limits<double>::infinity();
  if (options_.max_bridge_frames < 0) throw std::invalid_argument("max_bridge_frames must be >= 0");
  if (options_.history_style_refresh < 1) throw std::invalid_argument("history_style_refresh must be >= 1");
  if (options_.max_subjects < 1) throw std::invalid_argument("max_subjects must be >= 1");
  if (options_.shard_count < 1 || options_.shard_index >= options_.shard_count)
    throw std::invalid_argument("shard " + std::to_string(options_.shard_index) + "/" +
                                std::to_string(options_.shard_count) + ": the index must be below the count");
  shard_heard_.resize(options_.shard_count);
}

std::uint32_t shard_of(std::string_view subject_id, std::uint32_t count) {
  if (count == 0) throw std::invalid_argument("shard_of: the shard count must be >= 1");
  return static_cast<std::uint32_t>(fnv1a64(subject_id) % count);
}

SubjectState* SubjectTracker::subject(const std::string& id, Clock::time_point now, const std::string& what) {
  if (options_.shard_count > 1 && shard_of(id, options_.shard_count) != options_.shard_index) {
    ++other_shard_messages_;  // another node's subject: no state, no log line
    // Remembered (bounded like our own subjects) only to say whether someone serves it.
    auto seen = other_shard_subjects_.find(id);
    if (seen != other_shard_subjects_.end()) {
      seen->second = now;
    } else if (other_shard_subjects_.size() < options_.max_subjects) {
      other_shard_subjects_.emplace(id, now);
    }
    return nullptr;
  }
  auto it = subjects_.find(id);
  if (it != subjects_.end()) return &it->second;
  if (subjects_.size() >= options_.max_subjects) {
    // One counter and one log key for every refused id: nothing here grows with the flood.
    ReasonCount& c = unattributed_[RejectReason::kSubjectLimit];
    ++c.count;
    c.last_message = what + ": subject " + id + " refused, already tracking " +
                     std::to_string(subjects_.size()) + " subjects (the limit)";
    notices_.push_back(Notice{Notice::Level::kWarning, "", "subject_limit",
                              "rejected (subject_limit): " + c.last_message + "; " + std::to_string(c.count) +
                                  " message(s) refused so far"});
    return nullptr;
  }
  SubjectState& s = subjects_[id];
  s.id = id;
  s.last_activity = now;
  s.policy = predictor_.new_state();
  s.style_phase = fnv1a64(id) % static_cast<std::uint64_t>(options_.history_style_refresh);
  notice(s, "subject_new", "new subject " + id);
  return &s;
}

std::uint64_t SubjectTracker::subjects_refused() const {
  auto it = unattributed_.find(RejectReason::kSubjectLimit);
  return it == unattributed_.end() ? 0 : it->second.count;
}

bool SubjectTracker::hold_pose(SubjectState& s, const PoseInput& input) {
  const std::size_t size = input.wire_bytes;
  if (pending_bytes_ + size > options_.max_pending_bytes) return false;
  s.pending_poses.push_back(input);
  s.pending_bytes += size;
  pending_bytes_ += size;
  return true;
}

bool SubjectTracker::hold_demo(SubjectState& s, const StyleInput& input) {
  const std::size_t old_size = s.pending_demo ? s.pending_demo->wire_bytes : 0;
  const std::size_t size = input.wire_bytes;
  if (pending_bytes_ - old_size + size > options_.max_pending_bytes) return false;
  s.pending_demo = input;
  s.pending_bytes = s.pending_bytes - old_size + size;
  pending_bytes_ = pending_bytes_ - old_size + size;
  return true;
}

std::deque<PoseInput> SubjectTracker::take_pending_poses(SubjectState& s) {
  std::deque<PoseInput> out;
  out.swap(s.pending_poses);
  std::size_t size = 0;
  for (const auto& p : out) size += p.wire_bytes;
  s.pending_bytes -= size;
  pending_bytes_ -= size;
  return out;
}

const SubjectState* SubjectTracker::find(const std::string& subject) const {
  auto it = subjects_.find(subject);
  return it == subjects_.end() ? nullptr : &it->second;
}

void SubjectTracker::notice(const SubjectState& s, const std::string& key, const std::string& text,
                            Notice::Level level) {
  notices_.push_back(Notice{level, s.id, key, text});
}

void SubjectTracker::reject(SubjectState& s, RejectReason reason, const std::string& text) {
  ReasonCount& c = s.rejected[reason];
  ++c.count;
  c.last_message = text;
  const std::string key(to_string(reason));
  notice(s, key, "rejected (" + key + "): " + text, Notice::Level::kWarning);
}

template <typename T>
bool SubjectTracker::readable(SubjectState& s, const Result<T, Rejection>& values, std::uint32_t joint_count,
                              const std::string& where, const char* field) {
  if (!values) {
    reject(s, values.error().reason, where + ": " + values.error().message);
    return false;
  }
  if (static_cast<int>(joint_count) != s.joint_count) {
    reject(s, RejectReason::kSizeMismatch, where + ": " + field + " " + std::to_string(joint_count) +
                                               ", the skeleton has " + std::to_string(s.joint_count) + " joints");
    return false;
  }
  return true;
}

std::vector<Notice> SubjectTracker::take_notices() {
  std::vector<Notice> out;
  out.swap(notices_);
  return out;
}

void SubjectTracker::reset_history(SubjectState& s, const std::string& why) {
  const bool had = s.last_frame_index.has_value();
  s.recent.clear();
  s.policy = predictor_.new_state();
  s.last_frame_index.reset();
  s.frames_since_window = 0;
  s.windows_due = 0;
  s.frames_since_style_encode = 0;
  if (s.style.source == StyleSource::kHistory) s.style.b.resize(0);
  s.style_epoch = -1;
  s.style_clip_due = false;
  s.stream_frames = s.model_frames = s.phase_stream_frames = s.phase_model_frames = 0;
  if (had) {
    ++s.history_resets;
    notice(s, "history_reset", "history reset: " + why, Notice::Level::kWarning);
  }
}

void SubjectTracker::on_peer_status(const PeerStatus& peer, Clock::time_point now) {
  if (options_.shard_count < 2 || peer.shard_count != options_.shard_count) return;
  if (peer.shard_index >= options_.shard_count || peer.shard_index == options_.shard_index) return;
  shard_heard_[peer.shard_index] = now;
}

void SubjectTracker::on_rejected(const std::string& subject_id, const std::string& where, const Rejection& rejection,
                                 Clock::time_point now) {
  if (!subject_id.empty()) {
    if (SubjectState* s = subject(subject_id, now, where)) reject(*s, rejection.reason, rejection.message);
    return;
  }
  ReasonCount& c = unattributed_[rejection.reason];
  ++c.count;
  c.last_message = rejection.message;
  notices_.push_back(
      Notice{Notice::Level::kWarning, "", std::string(to_string(rejection.reason)), "rejected: " + rejection.message});
}

void SubjectTracker::on_skeleton(const SkeletonInput& msg, Clock::time_point now) {
  SubjectState* found = subject(msg.origin.subject, now, "skeleton/" + msg.origin.subject);
  if (!found) return;
  SubjectState& s = *found;
  if (!s.seen_pose) s.last_activity = now;
  const std::string key = request_key(msg.origin);
  if (s.skeleton && msg.origin.publisher == s.skeleton_publisher && msg.origin.sequence == s.skeleton_sequence &&
      msg.stable_id == s.skeleton_id)
    return;  // latched re-send
  if (key == s.rejected_skeleton_key && msg.stable_id == s.rejected_skeleton_id) return;
  const std::string source = "skeleton/" + s.id;
  const auto& skeleton = msg.skeleton;
  if (!skeleton) {
    reject(s, skeleton.error().reason, skeleton.error().message);
    return;
  }
  std::string problem;
  std::shared_ptr<const kinematics::Retargeter> to_model, to_subject;
  try {
    predictor_.check_skeleton(*skeleton, source);
  } catch (const InputError& e) {
    // Not the model's skeleton: one the model's can be driven from?
    try {
      const kinematics::JointMap map = kinematics::match_joints(*skeleton, predictor_.skeleton(), options_.joint_map);
      to_model = std::make_shared<const kinematics::Retargeter>(*skeleton, predictor_.skeleton(), map);
      to_subject = std::make_shared<const kinematics::Retargeter>(predictor_.skeleton(), *skeleton, to_model->inverse_map());
    } catch (const std::exception& r) {
      problem = std::string(e.what()) + "; and it cannot be retargeted: " + r.what();
    }
  }
  // Another frame rate is resampled to the model's (accept_pose), within bounds that keep the
  // work per stream frame small: up to 16 stream frames per model frame, or 4 model frames per
  // stream frame.
  const double ft = msg.frame_time_s, mft = predictor_.frame_time_s();
  if (problem.empty() && !(ft >= mft / 16 && ft <= 4 * mft))
    problem = source + ": frame time " + std::to_string(ft) + " s; the node resamples streams of " +
              std::to_string(mft / 16) + " to " + std::to_string(4 * mft) + " s a frame (the model's: " +
              std::to_string(mft) + " s)";
  const double stream_frame_time = kinematics::same_frame_rate(ft, mft) ? 0.0 : ft;
  if (!problem.empty()) {
    s.rejected_skeleton_id = msg.stable_id;
    s.rejected_skeleton_key = key;
    reject(s, RejectReason::kSkeletonMismatch, problem);
    for (const auto& p : take_pending_poses(s)) on_pose(p, now);
    return;
  }
  const bool changed = !s.skeleton || s.skeleton_id != msg.stable_id || s.stream_frame_time_s != stream_frame_time;
  s.skeleton_publisher = msg.origin.publisher;
  s.skeleton_sequence = msg.origin.sequence;
  if (changed) {
    if (s.skeleton) reset_history(s, "new skeleton " + hex_id(msg.stable_id));
    s.skeleton = *skeleton;
    s.skeleton_id = s.skeleton->stable_id();
    s.joint_count = s.skeleton->joint_count();
    s.rejected_skeleton_id = 0;
    s.rejected_skeleton_key.clear();
    s.to_model = to_model;
    s.to_subject = to_subject;
    s.stream_frame_time_s = stream_frame_time;
    notice(s, "skeleton", "skeleton " + hex_id(s.skeleton_id) + " accepted (" + std::to_string(s.joint_count) +
                              " joints)");
    s.mapping.clear();
    if (to_model) {
      s.mapping = "retargeted onto the model's skeleton: " + to_model->map().describe(*s.skeleton, predictor_.skeleton());
      notice(s, "retargeted", source + ": " + s.mapping);
    }
    if (stream_frame_time > 0) {
      const std::string note = kinematics::resampling_note(ft, mft) + "; windows at the stream's rate";
      s.mapping += (s.mapping.empty() ? "" : "; ") + note;
      notice(s, "resampled", source + ": " + note);
    }
  }
  if (!s.pending_poses.empty())
    for (const auto& p : take_pending_poses(s)) on_pose(p, now);
  if (s.pending_demo) {
    StyleInput pending = std::move(*s.pending_demo);
    s.pending_demo.reset();
    const std::size_t size = pending.wire_bytes;
    s.pending_bytes -= size;
    pending_bytes_ -= size;
    apply_style(s, pending);
  }
}

void SubjectTracker::on_pose(const PoseInput& msg, Clock::time_point now) {
  SubjectState* found = subject(msg.origin.subject, now, "pose/" + msg.origin.subject);
  if (!found) return;
  SubjectState& s = *found;
  s.last_activity = now;
  s.seen_pose = true;
  const std::string where = "pose/" + s.id + " frame " + std::to_string(msg.frame_index);
  if (!s.skeleton && s.rejected_skeleton_id == 0) {  // the first skeleton is on its way
    if (!hold_pose(s, msg)) {
      reject(s, RejectReason::kUnknownSkeleton,
             where + ": skeleton " + hex_id(msg.skeleton_id) + " unknown, and the " +
                 std::to_string(pending_bytes_) + " bytes held for skeletons are the node's limit");
      return;
    }
    if (s.pending_poses.size() <= options_.pending_frames) return;
    const PoseInput oldest = std::move(s.pending_poses.front());
    s.pending_poses.pop_front();
    const std::size_t size = oldest.wire_bytes;
    s.pending_bytes -= size;
    pending_bytes_ -= size;
    reject(s, RejectReason::kUnknownSkeleton,
           "pose/" + s.id + " frame " + std::to_string(oldest.frame_index) + ": skeleton " +
               hex_id(oldest.skeleton_id) + " unknown (no skeleton/" + s.id + " accepted yet)");
    return;
  }
  if (!s.skeleton || s.skeleton_id != msg.skeleton_id) {
    if (s.rejected_skeleton_id != 0 && msg.skeleton_id == s.rejected_skeleton_id)
      reject(s, RejectReason::kSkeletonMismatch, where + ": skeleton " + hex_id(msg.skeleton_id) +
                                                     " does not match the model");
    else
      reject(s, RejectReason::kUnknownSkeleton,
             where + ": skeleton " + hex_id(msg.skeleton_id) +
                 (s.skeleton ? " is not the subject's skeleton " + hex_id(s.skeleton_id)
                             : " unknown (no skeleton/" + s.id + " accepted yet)"));
    return;
  }
  const auto& pose = msg.pose;
  if (!readable(s, pose, msg.joint_count, where, "joint_count")) return;
  const std::uint64_t index = msg.frame_index;
  const std::uint64_t seq = msg.origin.sequence;
  std::optional<AcceptedFrame> last;
  if (s.last_frame_index) last = AcceptedFrame{*s.last_frame_index, s.last_sequence};
  const FrameOrder order = order_of_frame(last, index, seq, frame_rules_, !s.recent.empty());
  switch (order.verdict) {
    case FrameVerdict::kFirst:
    case FrameVerdict::kNext:
      break;
    case FrameVerdict::kDuplicate:
      reject(s, RejectReason::kDuplicate, where + ": frame index already accepted");
      return;
    case FrameVerdict::kOutOfOrder:
      reject(s, RejectReason::kOutOfOrder,
             where + ": arrived after frame " + std::to_string(last->frame_index) + " (dropped)");
      return;
    case FrameVerdict::kRestart:
      reset_history(s, "stream restarted (frame " + std::to_string(index) + " after " +
                           std::to_string(last->frame_index) + ")");
      break;
    case FrameVerdict::kBridged: {
      // As the frames came: on the subject's skeleton, at the stream's rate.
      const Eigen::VectorXd from = s.to_model || s.stream_frame_time_s > 0 ? s.last_pose : s.recent.back();
      for (std::uint64_t k = 1; k <= order.missing; ++k)
        accept_pose(s, kinematics::interpolate_pose(from, *pose, static_cast<double>(k) / static_cast<double>(order.missing + 1)));
      ++s.gaps_bridged;
      s.frames_bridged += order.missing;
      notice(s, "gap_bridged", where + ": gap of " + std::to_string(order.missing) + " frame(s) bridged");
      break;
    }
    case FrameVerdict::kGapReset:
      reset_history(s, where + ": gap of " + std::to_string(order.missing) + " frames (longer than " +
                           std::to_string(options_.max_bridge_frames) + ")");
      break;
  }
  if (!s.last_frame_index && s.first_frame_index == 0) s.first_frame_index = index;
  s.last_frame_index = index;
  s.reported_last_index = index;
  s.last_sequence = seq;
  s.last_publisher = msg.origin.publisher;
  s.last_capture_time = msg.capture_time;
  s.last_receive = now;
  ++s.frames_in;
  accept_pose(s, *pose);
  take_history_style_clip(s);
}

void SubjectTracker::accept_pose(SubjectState& s, const Eigen::VectorXd& pose) {
  if (s.to_model || s.stream_frame_time_s > 0) s.last_pose = pose;
  if (s.stream_frame_time_s == 0) {
    // On the model's skeleton: the subject's own pose as it is (the common path, one copy).
    observe_model_frame(s, s.to_model ? s.to_model->apply_pose(pose) : pose);
  } else {
    // Another frame rate: the model's frames that fall after the previous stream frame and up
    // to this one, interpolated between the two. Frames are placed by their index (frame k at
    // k frame times), so the arrival jitter of a network does not move them.
    Eigen::VectorXd on_model = s.to_model ? s.to_model->apply_pose(pose) : pose;
    const int ti = kinematics::translation_index();
    if (s.stream_frames > 0 && (on_model.segment<3>(ti) - s.last_model_pose.segment<3>(ti)).norm() > cut_distance_) {
      // A cut (a take starting over, a tracker that lost and found the body): a frame made up
      // between the two would be nowhere. The model's frames start again from this one.
      s.phase_stream_frames = s.stream_frames;
      s.phase_model_frames = s.model_frames;
    }
    const double ft = s.stream_frame_time_s, mft = predictor_.frame_time_s();
    const double t = static_cast<double>(s.stream_frames - s.phase_stream_frames) * ft;
    for (double tk = static_cast<double>(s.model_frames - s.phase_model_frames) * mft; tk <= t + 1e-6 * mft;
         tk = static_cast<double>(s.model_frames - s.phase_model_frames) * mft) {
      if (s.stream_frames == s.phase_stream_frames)
        observe_model_frame(s, on_model);
      else
        observe_model_frame(s, kinematics::interpolate_pose(s.last_model_pose, on_model,
                                                            std::clamp((tk - (t - ft)) / ft, 0.0, 1.0)));
      ++s.model_frames;
    }
    s.last_model_pose = std::move(on_model);
    ++s.stream_frames;
  }
  if (++s.frames_since_window >= stride_) {
    s.frames_since_window = 0;
    ++s.windows_due;
  }
}

void SubjectTracker::observe_model_frame(SubjectState& s, Eigen::VectorXd pose) {
  s.recent.push_back(std::move(pose));
  predictor_.observe(*s.policy, s.recent.back());
  while (s.recent.size() > keep_frames_) s.recent.pop_front();
  ++s.frames_since_style_encode;
}

PoseSequence SubjectTracker::at_stream_rate(const SubjectState& s, const PoseSequence& rollout) const {
  // The newest stream frame is `offset` after the newest model frame (0 <= offset < a model frame).
  const double ft = s.stream_frame_time_s, mft = predictor_.frame_time_s();
  const double offset = static_cast<double>(s.stream_frames - 1 - s.phase_stream_frames) * ft -
                        static_cast<double>(s.model_frames - 1 - s.phase_model_frames) * mft;
  return kinematics::continue_at_rate(s.recent.back(), rollout, mft, offset, ft);
}

void SubjectTracker::on_style(const StyleInput& msg, Clock::time_point now) {
  SubjectState* found = subject(msg.origin.subject, now, "style/" + msg.origin.subject);
  if (!found) return;
  SubjectState& s = *found;
  if (!s.seen_pose) s.last_activity = now;
  const std::string key = request_key(msg.origin);
  if (key == s.style_request_key) return;  // latched re-send of the request acted on
  if (msg.request == StyleInput::Request::kDemonstration && !s.skeleton) {
    if (!hold_demo(s, msg))
      reject(s, RejectReason::kUnknownSkeleton,
             "style/" + s.id + " (" + key + "): demonstration before the subject's skeleton, and the " +
                 std::to_string(pending_bytes_) + " bytes held for skeletons are the node's limit");
    return;
  }
  apply_style(s, msg);
}

void SubjectTracker::apply_style(SubjectState& s, const StyleInput& msg) {
  s.style_request_key = request_key(msg.origin);
  const std::string where = "style/" + s.id + " (" + s.style_request_key + ")";
  StyleInUse next;
  next.request_publisher_id = msg.origin.publisher;
  next.request_sequence = msg.origin.sequence;
  if (msg.request == StyleInput::Request::kClear) {
    next = StyleInUse{};
  } else if (msg.request == StyleInput::Request::kDemonstration) {
    if (msg.skeleton_id != s.skeleton_id) {
      reject(s, RejectReason::kDemoSkeleton, where + ": demonstration of skeleton " + hex_id(msg.skeleton_id) +
                                                 ", the subject's is " + hex_id(s.skeleton_id));
      return;
    }
    const auto& poses = msg.demonstration;
    if (!readable(s, poses, msg.joint_count, where, "clip.joint_count")) return;
    if (poses->rows() < predictor_.demo_min()) {
      reject(s, RejectReason::kDemoTooShort, where + ": demonstration has " + std::to_string(poses->rows()) +
                                                        " frames, the model needs at least " +
                                                        std::to_string(predictor_.demo_min()));
      return;
    }
    // On the model's skeleton (the subject's own when it is the model's).
    std::optional<PoseSequence> retargeted;
    if (s.to_model) retargeted = s.to_model->apply_poses(*poses);
    const PoseSequence& demo = retargeted ? *retargeted : *poses;
    try {
      next.b = predictor_.encode_behavior(demo);
    } catch (const std::exception& e) {
      reject(s, RejectReason::kInconsistent, where + ": " + e.what());
      return;
    }
    next.source = StyleSource::kDemonstration;
    next.name = msg.style_name;
    if (adapter_ && poses->rows() >= adapter_->min_demo_frames()) {
      std::size_t adapted = 0;
      for (const auto& [id, other] : subjects_) adapted += other.style.adapted != nullptr && id != s.id;
      const bool room = adapted < options_.max_adapted &&
                        (adapted + 1) * adapter_->adapted_bytes() <= options_.max_adapted_bytes;
      if (room && adapter_->submit({s.id, s.style_request_key, demo})) {
        // The subject keeps its style until the adapted one is ready (apply_adaptations).
        s.adapting = std::move(next);
        s.adapting_key = s.style_request_key;
        notice(s, "adapting", "adapting to demonstration '" + s.adapting.name + "' (" + where + ")");
        return;
      }
      ++adaptations_refused_;
      notice(s, "adapt_refused",
             where + ": not adapted (" + std::to_string(adapted) + " adapted subjects, the node's limit is " +
                 std::to_string(options_.max_adapted) + " or " + std::to_string(options_.max_adapted_bytes) +
                 " bytes, or the adaptation queue is full): b alone",
             Notice::Level::kWarning);
    }
  } else {
    const Eigen::VectorXf* b = library_ ? library_->find(msg.preset) : nullptr;
    if (!b) {
      reject(s, RejectReason::kUnknownPreset, where + ": no preset named '" + msg.preset + "'" +
                                                  (library_ && library_->size() ? "" : " (no --style-library)"));
      return;
    }
    next.b = *b;
    next.source = StyleSource::kPreset;
    next.name = msg.preset;
  }
  s.style = std::move(next);
  s.style_clip_due = false;  // a clear takes a clip of its own (refresh_history_style)
  s.adapting = StyleInUse{};  // a newer request supersedes an adaptation in flight
  s.adapting_key.clear();
  s.frames_since_style_encode = 0;
  notice(s, "style", "style now " + std::string(to_string(s.style.source)) +
                         (s.style.name.empty() ? "" : " '" + s.style.name + "'") + " (" + where + ")");
}

// The clip a HISTORY b is encoded from: the subject's last demo_length frames at the first
// frame of each refresh period, taken here as the frames arrive, so that b depends on the frame
// indices alone and not on when the loop gets round to the window (a node that fell behind
// encodes the same clip, later): two nodes on one stream publish the same windows.
void SubjectTracker::take_history_style_clip(SubjectState& s) {
  if (s.style.source != StyleSource::kHistory || !s.last_frame_index) return;
  const auto epoch = static_cast<std::int64_t>((*s.last_frame_index + s.style_phase) /
                                               static_cast<std::uint64_t>(options_.history_style_refresh));
  if (epoch == s.style_epoch && (s.style_clip_due || s.style.b.size() != 0)) return;
  const std::size_t n = std::min<std::size_t>(s.recent.size(), static_cast<std::size_t>(predictor_.demo_length()));
  if (n < 2) return;  // taken at the next frame
  s.style_clip.resize(static_cast<Eigen::Index>(n), s.recent.back().size());
  for (std::size_t i = 0; i < n; ++i)
    s.style_clip.row(static_cast<Eigen::Index>(i)) = s.recent[s.recent.size() - n + i].transpose();
  s.style_clip_due = true;
  s.style_clip_frame = *s.last_frame_index;
  s.style_epoch = epoch;
}

void SubjectTracker::refresh_history_style(SubjectState& s, bool defer) {
  if (s.style.source != StyleSource::kHistory) return;
  if (!s.style_clip_due && s.style.b.size() == 0) take_history_style_clip(s);  // none since a reset or a clear
  if (!s.style_clip_due) {
    if (s.style.b.size() == 0) s.style.b = Eigen::VectorXf::Zero(predictor_.latent());  // < 2 frames yet
    return;
  }
  // The window of the clip's own frame keeps the b before (the rule that lets the node encode
  // after publishing); a later window, or the first, needs the new one now.
  if (defer && s.style.b.size() != 0 && s.last_frame_index && *s.last_frame_index == s.style_clip_frame) return;
  s.style_clip_due = false;
  s.style.b = predictor_.encode_behavior(s.style_clip);
  s.frames_since_style_encode = 0;
}

void SubjectTracker::encode_deferred_styles() {
  for (auto& [id, s] : subjects_) {
    if (!s.style_clip_due || s.style.source != StyleSource::kHistory || s.style.b.size() == 0) continue;
    try {
      refresh_history_style(s, /*defer=*/false);
    } catch (const std::exception& e) {
      reject(s, RejectReason::kInconsistent, "style from history: " + std::string(e.what()));
      s.style_clip_due = false;  // the b before stays
    }
  }
}

std::vector<std::string> SubjectTracker::due_subjects() const {
  std::vector<std::string> out;
  for (const auto& [id, s] : subjects_)
    if (s.windows_due > 0 && s.policy && s.policy->frames_observed() > 0) out.push_back(id);
  return out;
}

void SubjectTracker::apply_adaptations() {
  if (!adapter_) return;
  for (auto& r : adapter_->take_finished()) {
    auto it = subjects_.find(r.subject);
    if (it == subjects_.end() || it->second.adapting_key != r.request_key) continue;  // gone or superseded
    SubjectState& s = it->second;
    const std::string where = "style/" + s.id + " (" + r.request_key + ")";
    StyleInUse next = std::move(s.adapting);
    s.adapting = StyleInUse{};
    s.adapting_key.clear();
    if (!r.predictor) {
      reject(s, RejectReason::kInconsistent, where + ": adaptation failed: " + r.error);
      continue;
    }
    next.b = r.b;
    next.adapted = r.predictor;
    next.adapt_seconds = r.seconds;
    next.adapt_steps = r.steps;
    s.style = std::move(next);
    s.frames_since_style_encode = 0;
    ++adaptations_done_;
    char secs[32];
    std::snprintf(secs, sizeof secs, "%.2f", r.seconds);
    notice(s, "style", "style now " + std::string(to_string(s.style.source)) + " '" + s.style.name + "', adapted in " +
                           secs + " s, " + std::to_string(r.steps) + " steps (" + where + ")");
  }
}

std::vector<ComputedWindow> SubjectTracker::compute_due() {
  apply_adaptations();
  const model::SpreadCalibration* spread = options_.spread.get();
  const std::size_t per_subject = 1 + (spread ? static_cast<std::size_t>(spread->samples()) : 0);
  std::vector<SubjectState*> batch;
  // Each subject's rollouts: its style, then the spread's samples (rollouts[i] for batch[i]).
  std::vector<std::vector<Eigen::VectorXf>> sample_styles;
  std::vector<const PredictorState*> states;
  std::vector<const Eigen::VectorXf*> styles;
  for (auto& [id, s] : subjects_) {
    if (s.windows_due <= 0 || !s.policy || s.policy->frames_observed() == 0) continue;
    try {
      refresh_history_style(s, /*defer=*/true);
    } catch (const std::exception& e) {
      reject(s, RejectReason::kInconsistent, "style from history: " + std::string(e.what()));
      s.style.b = Eigen::VectorXf::Zero(predictor_.latent());
    }
    s.windows_skipped += static_cast<std::uint64_t>(s.windows_due - 1);
    s.windows_due = 0;
    batch.push_back(&s);
    sample_styles.push_back(spread ? spread_styles(s.style.b, *spread) : std::vector<Eigen::VectorXf>{});
  }
  std::vector<ComputedWindow> out;
  if (batch.empty()) return out;
  for (std::size_t i = 0; i < batch.size(); ++i) {
    if (batch[i]->style.adapted) continue;  // its own decoder: rolled out alone below
    states.push_back(batch[i]->policy.get());
    styles.push_back(&batch[i]->style.b);
    for (const auto& b : sample_styles[i]) {
      states.push_back(batch[i]->policy.get());
      styles.push_back(&b);
    }
  }
  std::vector<PoseSequence> predicted;
  try {
    if (!states.empty()) predictor_.rollout_batch(states, styles, horizon_, predicted);
  } catch (const std::exception&) {
    predicted.clear();  // one bad subject must not cost the others: go one by one
  }
  out.reserve(batch.size());
  std::size_t batched = 0;  // index into predicted of the next subject without an adapted decoder
  for (std::size_t i = 0; i < batch.size(); ++i) {
    SubjectState& s = *batch[i];
    try {
      std::vector<PoseSequence> rollouts;  // the window, then its samples
      if (s.style.adapted || predicted.size() != states.size()) {
        const Predictor& p = s.style.adapted ? *s.style.adapted : predictor_;
        std::vector<const PredictorState*> own(per_subject, s.policy.get());
        std::vector<const Eigen::VectorXf*> own_styles{&s.style.b};
        for (const auto& b : sample_styles[i]) own_styles.push_back(&b);
        p.rollout_batch(own, own_styles, horizon_, rollouts);
      } else {
        for (std::size_t k = 0; k < per_subject; ++k) rollouts.push_back(std::move(predicted[batched++]));
      }
      for (PoseSequence& poses : rollouts) {
        if (s.stream_frame_time_s > 0) poses = at_stream_rate(s, poses);
        if (s.to_subject) poses = s.to_subject->apply_poses(poses);
      }
      ComputedWindow w;
      w.subject = s.id;
      w.skeleton = &*s.skeleton;
      w.skeleton_id = s.skeleton_id;
      w.frame_time_s = s.stream_frame_time_s > 0 ? s.stream_frame_time_s : predictor_.frame_time_s();
      if (spread) {
        const auto published = window_positions(*s.skeleton, rollouts[0]);
        std::vector<std::vector<kinematics::JointPositions>> samples;
        for (std::size_t k = 1; k < rollouts.size(); ++k) samples.push_back(window_positions(*s.skeleton, rollouts[k]));
        w.spread = sample_spread(published, samples);
        apply_spread_scale(w.spread, *spread, w.frame_time_s);
      }
      w.poses = std::move(rollouts[0]);
      w.first_frame_index = *s.last_frame_index + 1;
      w.capture_time = s.last_capture_time;
      w.model_id = predictor_.model_id();
      w.style = s.style;
      w.last_receive = s.last_receive;
      out.push_back(std::move(w));
    } catch (const std::exception& e) {
      reject(s, RejectReason::kInconsistent, "prediction failed: " + std::string(e.what()));
    }
  }
  return out;
}

void SubjectTracker::record_published(const std::string& subject, std::chrono::nanoseconds latency,
                                      Clock::time_point now) {
  auto it = subjects_.find(subject);
  if (it == subjects_.end()) return;
  ++it->second.windows_out;
  it->second.latency.add(latency, now);
  all_latency_.add(latency, now);
}

std::vector<std::string> SubjectTracker::expire(Clock::time_point now) {
  for (auto it = other_shard_subjects_.begin(); it != other_shard_subjects_.end();)
    it = now - it->second > options_.subject_timeout ? other_shard_subjects_.erase(it) : std::next(it);
  std::vector<std::string> out;
  for (auto it = subjects_.begin(); it != subjects_.end();) {
    if (now - it->second.last_activity > options_.subject_timeout) {
      out.push_back(it->first);
      notice(it->second, "subject_dropped",
             "subject " + it->first + " dropped: silent for more than " +
                 std::to_string(options_.subject_timeout.count()) + " ms",
             Notice::Level::kWarning);
      pending_bytes_ -= it->second.pending_bytes;
      dropped_.push_back(it->second.summary(now));
      while (dropped_.size() > options_.dropped_kept) dropped_.pop_front();
      ++subjects_dropped_;
      it = subjects_.erase(it);
    } else {
      ++it;
    }
  }
  return out;
}

}  // namespace stylecast::runtime
