#include "faults.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::sim {
namespace {

void check_probability(double p, const char* flag) {
  if (!(p >= 0.0 && p <= 1.0)) {
    std::ostringstream os;
    os << flag << " " << p << ": must be a probability in [0, 1]";
    throw std::invalid_argument(os.str());
  }
}

void check_size(double value, const char* flag) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    std::ostringstream os;
    os << flag << " " << value << ": must be >= 0";
    throw std::invalid_argument(os.str());
  }
}

std::int64_t to_ns(double seconds) { return std::llround(seconds * 1e9); }

std::string subject_of(const std::string& topic) {
  const auto parsed = transport::parse_topic(topic);
  return parsed ? parsed->name : topic;
}

}  // namespace

void FaultOptions::validate() const {
  check_probability(drop_p, "--drop");
  check_probability(duplicate_p, "--duplicate");
  check_probability(reorder_p, "--reorder");
  check_probability(nan_p, "--nan");
  check_probability(truncate_p, "--truncate");
  check_probability(garbage_p, "--garbage");
  if (nan_burst < 1) throw std::invalid_argument("--nan-burst " + std::to_string(nan_burst) + ": must be >= 1");
  check_size(jitter_ms, "--jitter-ms");
  check_size(pause_every_s, "--pause-every");
  check_size(pause_for_s, "--pause-for");
  if ((pause_every_s > 0.0) != (pause_for_s > 0.0))
    throw std::invalid_argument("--pause-every and --pause-for go together: give both or neither");
  if (pause_every_s > 0.0 && pause_for_s >= pause_every_s)
    throw std::invalid_argument("--pause-for " + std::to_string(pause_for_s) + " s must be shorter than --pause-every " +
                                std::to_string(pause_every_s) + " s (the rig would never run)");
}

std::string_view to_string(Fault fault) {
  switch (fault) {
    case Fault::kDrop: return "drop";
    case Fault::kDuplicate: return "duplicate";
    case Fault::kReorder: return "reorder";
    case Fault::kJitter: return "jitter";
    case Fault::kNan: return "nan";
    case Fault::kTruncate: return "truncate";
    case Fault::kGarbage: return "garbage";
    case Fault::kPause: return "pause";
    case Fault::kSkipped: return "skipped";
  }
  return "invalid";
}

std::string FaultCounts::to_text() const {
  std::string text;
  for (const Fault fault : kAllFaults) {
    if (!text.empty()) text += ", ";
    text += std::string(to_string(fault)) + " " + std::to_string((*this)[fault]);
  }
  return text;
}

// ---------------------------------------------------------------------------------------
// PauseSchedule

PauseSchedule::PauseSchedule(SteadyClock::time_point origin, double every_s, double for_s)
    : origin_(origin), every_ns_(to_ns(every_s)), for_ns_(to_ns(for_s)) {
  if (every_ns_ < 0 || for_ns_ < 0 || (every_ns_ > 0 && for_ns_ >= every_ns_) || (every_ns_ == 0 && for_ns_ != 0))
    throw std::invalid_argument("PauseSchedule: need 0 < pause_for_s < pause_every_s");
  if (for_ns_ == 0) every_ns_ = 0;
}

std::optional<PauseSchedule::Window> PauseSchedule::window_at(SteadyClock::time_point time) const {
  if (!enabled() || time < origin_) return std::nullopt;
  const std::int64_t since = std::chrono::duration_cast<std::chrono::nanoseconds>(time - origin_).count();
  const std::int64_t k = since / every_ns_;
  if (k == 0 || since - k * every_ns_ >= for_ns_) return std::nullopt;  // the first period always runs
  Window window;
  window.index = static_cast<std::uint64_t>(k);
  window.start = origin_ + std::chrono::duration_cast<SteadyClock::duration>(std::chrono::nanoseconds(k * every_ns_));
  window.end = window.start + std::chrono::duration_cast<SteadyClock::duration>(std::chrono::nanoseconds(for_ns_));
  return window;
}

// ---------------------------------------------------------------------------------------
// FaultyPoseOutbox

FaultyPoseOutbox::FaultyPoseOutbox(const FaultOptions& options) : options_(options) {
  options_.validate();
  for (std::size_t i = 0; i < engines_.size(); ++i) {
    std::seed_seq seq{static_cast<std::uint32_t>(options.seed), static_cast<std::uint32_t>(options.seed >> 32),
                      static_cast<std::uint32_t>(i)};
    engines_[i].seed(seq);
  }
}

bool FaultyPoseOutbox::chance(Fault fault, double p) {
  // Always one draw, also for p = 0 or 1, so that each engine's sequence depends on the frame
  // count alone.
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(engines_[static_cast<std::size_t>(fault)]);
  return u < p;
}

void FaultyPoseOutbox::note(Fault fault, const std::string& topic, const msgs::PoseFrame& frame,
                            SteadyClock::time_point when, std::string detail) {
  FaultRecord r;
  r.fault = fault;
  r.when = when;
  r.subject = subject_of(topic);
  r.sequence = frame.header().sequence();
  r.frame_index = frame.frame_index();
  r.detail = std::move(detail);
  record(std::move(r));
}

void FaultyPoseOutbox::record(FaultRecord record) {
  counts_.add(record.fault, record.fault == Fault::kSkipped ? record.frames : 1);
  records_.push_back(std::move(record));
}

std::vector<FaultRecord> FaultyPoseOutbox::take_records() {
  std::vector<FaultRecord> out;
  out.swap(records_);
  return out;
}

void FaultyPoseOutbox::enqueue(Pending pending, SteadyClock::time_point send_at) {
  // A subject's messages never overtake each other: jitter delays, it does not reorder.
  auto [it, inserted] = last_send_at_.try_emplace(pending.topic, send_at);
  if (!inserted) it->second = send_at = std::max(send_at, it->second);
  queue_.emplace(send_at, std::move(pending));
}

void FaultyPoseOutbox::submit(const std::string& topic, msgs::PoseFrame frame, SteadyClock::time_point deadline) {
  // Every decision draws first, whatever the others decide (see engines_).
  const bool drop = chance(Fault::kDrop, options_.drop_p);
  const bool nan_strike = chance(Fault::kNan, options_.nan_p);
  // A burst goes on whatever this frame's draw says; a strike during a burst does not extend it.
  NanBurst& burst = nan_bursts_[topic];
  const bool nan = nan_strike || burst.left > 0;
  if (burst.left > 0)
    --burst.left;
  else if (nan_strike)
    burst.left = options_.nan_burst - 1;
  const bool truncate = chance(Fault::kTruncate, options_.truncate_p);
  const bool garbage = chance(Fault::kGarbage, options_.garbage_p);
  const bool duplicate = chance(Fault::kDuplicate, options_.duplicate_p);
  const bool reorder = chance(Fault::kReorder, options_.reorder_p);
  const double jitter_ms =
      std::uniform_real_distribution<double>(0.0, options_.jitter_ms)(engines_[static_cast<std::size_t>(Fault::kJitter)]);

  if (drop) {
    note(Fault::kDrop, topic, frame, deadline);
    return;
  }

  Pending pending;
  pending.topic = topic;
  if (nan) {
    // One value, anywhere in the pose: the receiver must check all of them.
    auto& nan_engine = engines_[static_cast<std::size_t>(Fault::kNan)];
    const int slots = 3 + frame.rotations_wxyz_size();
    // Drawn on strikes only, so the NaN engine is drawn exactly as without bursts.
    const int slot = nan_strike ? std::uniform_int_distribution<int>(0, slots - 1)(nan_engine)
                                : std::min(burst.slot, slots - 1);
    burst.slot = slot;
    const double q_nan = std::numeric_limits<double>::quiet_NaN();
    std::string field;
    if (slot < 3) {
      msgs::Vector3* root = frame.mutable_root_position();
      if (slot == 0) root->set_x(q_nan);
      if (slot == 1) root->set_y(q_nan);
      if (slot == 2) root->set_z(q_nan);
      field = std::string("root_position.") + "xyz"[slot];
    } else {
      frame.set_rotations_wxyz(slot - 3, q_nan);
      field = "rotations_wxyz[" + std::to_string(slot - 3) + "]";
    }
    note(Fault::kNan, topic, frame, deadline, field);
  } else if (truncate) {
    pending.corruption = Corruption::kTruncate;
    pending.truncate_fraction = std::uniform_real_distribution<double>(
        0.0, 1.0)(engines_[static_cast<std::size_t>(Fault::kTruncate)]);
    note(Fault::kTruncate, topic, frame, deadline);
  } else if (garbage) {
    auto& garbage_engine = engines_[static_cast<std::size_t>(Fault::kGarbage)];
    const int length = std::uniform_int_distribution<int>(1, 2 * std::max(1, static_cast<int>(frame.ByteSizeLong())))(
        garbage_engine);
    pending.corruption = Corruption::kGarbage;
    pending.garbage.resize(static_cast<std::size_t>(length));
    for (char& c : pending.garbage) c = static_cast<char>(std::uniform_int_distribution<int>(0, 255)(garbage_engine));
    // Field number 0 is invalid in every protobuf encoding: random bytes never parse by luck.
    pending.garbage[0] = '\0';
    note(Fault::kGarbage, topic, frame, deadline, std::to_string(length) + " bytes");
  }
  const bool intact = !nan && pending.corruption == Corruption::kNone;

  const SteadyClock::time_point send_at =
      deadline + std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double, std::milli>(jitter_ms));
  if (options_.jitter_ms > 0.0 && jitter_ms > 0.0) counts_.add(Fault::kJitter);

  auto held = held_.find(topic);
  if (intact && reorder && held == held_.end()) {
    // Kept until the next intact frame of the topic, which then goes first.
    if (duplicate) note(Fault::kDuplicate, topic, frame, deadline);
    pending.frame = std::move(frame);
    pending.send_twice = duplicate;
    held_.emplace(topic, std::make_pair(std::move(pending), deadline));
    return;
  }

  const std::uint64_t sequence = frame.header().sequence();
  pending.frame = std::move(frame);
  if (intact && duplicate) {
    note(Fault::kDuplicate, topic, pending.frame, deadline);
    enqueue(pending, send_at);
  }
  enqueue(std::move(pending), send_at);

  if (intact && held != held_.end()) {
    auto [held_pending, held_deadline] = std::move(held->second);
    held_.erase(held);
    note(Fault::kReorder, topic, held_pending.frame, held_deadline, "after sequence " + std::to_string(sequence));
    if (held_pending.send_twice) enqueue(held_pending, send_at);
    enqueue(std::move(held_pending), send_at);
  }
}

void FaultyPoseOutbox::flush(const std::string& topic) {
  auto held = held_.find(topic);
  if (held == held_.end()) return;
  auto [pending, deadline] = std::move(held->second);
  held_.erase(held);
  if (pending.send_twice) enqueue(pending, deadline);
  enqueue(std::move(pending), deadline);
}

std::vector<transport::Multipart> FaultyPoseOutbox::take_due(SteadyClock::time_point now) {
  std::vector<transport::Multipart> out;
  while (!queue_.empty() && queue_.begin()->first <= now) {
    Pending pending = std::move(queue_.begin()->second);
    queue_.erase(queue_.begin());
    *pending.frame.mutable_header()->mutable_publish_time() = transport::now_timestamp();
    transport::Multipart frames = transport::encode(pending.topic, pending.frame);
    switch (pending.corruption) {
      case Corruption::kNone: break;
      case Corruption::kTruncate: {
        // Strictly shorter: rotations_wxyz is the last field, so any cut loses part of it.
        const std::size_t size = frames[2].size();
        const auto keep = static_cast<std::size_t>(std::floor(pending.truncate_fraction * static_cast<double>(size)));
        frames[2].resize(std::min(keep, size - 1));
        break;
      }
      case Corruption::kGarbage: frames[2] = pending.garbage; break;
    }
    out.push_back(std::move(frames));
    ++messages_out_;
  }
  return out;
}

SteadyClock::time_point FaultyPoseOutbox::next_due() const {
  return queue_.empty() ? SteadyClock::time_point::max() : queue_.begin()->first;
}

}  // namespace stylecast::sim
