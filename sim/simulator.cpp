#include "simulator.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/latched_publisher.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::sim {
namespace {

using namespace std::chrono_literals;

// Longest sleep of the loop: how quickly a stop request is noticed.
constexpr auto kMaxSleep = 50ms;
// With linger 0 closing the socket discards what the I/O thread has not written yet: give
// it this long to send the last messages.
constexpr auto kDrainTime = 100ms;

double seconds_between(SteadyClock::time_point from, SteadyClock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

std::string fixed(double value, int decimals) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(decimals) << value;
  return os.str();
}

// A style event, resolved: the message to publish (header stamped when it is sent).
struct PreparedEvent {
  StyleEvent event;
  msgs::StyleDemo message;
  SteadyClock::time_point due;
};

struct Subject {
  std::unique_ptr<SubjectStream> stream;
  std::string pose_topic;
  std::string skeleton_topic;
  std::string style_topic;
  std::uint64_t published_skeleton_id = 0;
  double published_frame_time_s = 0.0;
  std::uint64_t frames = 0;
  std::uint64_t last_frame_index = 0;
  double clock_minus_index_frames = 0.0;  // when the last frame was produced
  bool flushed = false;
};

}  // namespace

std::string_view to_string(RunSummary::End end) {
  switch (end) {
    case RunSummary::End::kDuration: return "duration";
    case RunSummary::End::kSignal: return "signal";
    case RunSummary::End::kFinished: return "finished";
  }
  return "invalid";
}

std::string RunSummary::to_line() const {
  std::ostringstream os;
  os << "stylecast-sim: done (" << to_string(end) << ") after " << fixed(elapsed_s, 2) << " s: " << frames
     << " frames, " << pose_messages << " pose messages, " << subjects.size() << " subject"
     << (subjects.size() == 1 ? "" : "s");
  double worst = 0.0;
  for (const SubjectSummary& s : subjects) worst = std::max(worst, s.clock_minus_index_frames);
  os << "; clock - frame index " << fixed(worst, 3) << " frames; lateness max " << fixed(max_lateness_ms, 2)
     << " ms, mean " << fixed(mean_lateness_ms, 3) << " ms; faults: " << faults.to_text();
  return os.str();
}

std::string RunSummary::to_json() const {
  nlohmann::json j;
  j["end"] = std::string(to_string(end));
  j["endpoint"] = endpoint;
  j["elapsed_s"] = elapsed_s;
  j["frames"] = frames;
  j["pose_messages"] = pose_messages;
  j["lateness_ms"] = {{"max", max_lateness_ms}, {"mean", mean_lateness_ms}};
  nlohmann::json fault_counts = nlohmann::json::object();
  for (const Fault fault : kAllFaults) fault_counts[std::string(to_string(fault))] = faults[fault];
  j["faults"] = fault_counts;
  j["subjects"] = nlohmann::json::array();
  for (const SubjectSummary& s : subjects)
    j["subjects"].push_back({{"name", s.name},
                             {"frames", s.frames},
                             {"last_frame_index", s.last_frame_index},
                             {"takes_started", s.takes_started},
                             {"takes_skipped", s.takes_skipped},
                             {"clock_minus_index_frames", s.clock_minus_index_frames},
                             {"finished", s.finished}});
  return j.dump(2) + "\n";
}

// ---------------------------------------------------------------------------------------

struct Simulator::Impl {
  SimOptions options;
  std::ostream& log;
  transport::Context context;
  transport::Publisher publisher;
  transport::LatchedPublisher latched;
  std::string endpoint;
  std::vector<Subject> subjects;
  std::vector<PreparedEvent> events;
  FaultyPoseOutbox outbox;
  std::ofstream fault_log;
  bool ran = false;

  Impl(SimOptions opts, std::ostream& log_stream)
      : options(std::move(opts)),
        log(log_stream),
        publisher(context, options.publisher_id,
                  [&] {
                    transport::SocketOptions socket_options;
                    socket_options.curve = options.curve;
                    return socket_options;
                  }()),
        latched(publisher, options.latch_period),
        outbox(options.faults) {
    if (!(options.rate > 0.0) || !std::isfinite(options.rate))
      throw std::invalid_argument("--rate " + std::to_string(options.rate) + ": must be > 0");
    if (options.duration_s && !(*options.duration_s > 0.0))
      throw std::invalid_argument("--duration " + std::to_string(*options.duration_s) + ": must be > 0");
    if (!(options.status_period_s > 0.0)) throw std::invalid_argument("--status-period must be > 0");
    if (options.subjects.empty())
      throw std::invalid_argument("nothing to replay: give --bvh, --h36m or a --scenario with subjects");
    prepare_subjects();
    prepare_events();
    if (!options.fault_log.empty()) {
      fault_log.open(options.fault_log, std::ios::trunc);
      if (!fault_log) throw InputError(options.fault_log.string(), "cannot write the fault log");
    }
    endpoint = publisher.bind(options.endpoint);
    if (!options.endpoint_file.empty()) write_file_atomically(options.endpoint_file, endpoint + "\n");
  }

  void prepare_subjects() {
    std::vector<std::string> names;
    for (SubjectConfig& config : options.subjects) {
      if (!transport::is_valid_name(config.name))
        throw InputError(config.origin.empty() ? "--subject" : config.origin,
                         "subject name '" + config.name + "': use 1-64 characters of [A-Za-z0-9_.-]");
      if (std::find(names.begin(), names.end(), config.name) != names.end())
        throw InputError(config.origin.empty() ? config.source.string() : config.origin,
                         "subject '" + config.name + "' is defined twice");
      names.push_back(config.name);
      Subject subject;
      subject.pose_topic = transport::pose_topic(config.name);
      subject.skeleton_topic = transport::skeleton_topic(config.name);
      subject.style_topic = transport::style_topic(config.name);
      subject.stream = std::make_unique<SubjectStream>(
          config, SteadyClock::now(), options.rate, [this](const std::string& message) {
            log << "stylecast-sim: " << message << std::endl;
          });
      subjects.push_back(std::move(subject));
    }
  }

  Subject* find_subject(const std::string& name) {
    for (Subject& s : subjects)
      if (s.stream->name() == name) return &s;
    return nullptr;
  }

  void prepare_events() {
    for (const StyleEvent& event : options.events) {
      Subject* subject = find_subject(event.subject);
      if (subject == nullptr) {
        std::string known;
        for (const Subject& s : subjects) known += (known.empty() ? "" : ", ") + s.stream->name();
        throw InputError(event.origin, "subject '" + event.subject + "' is not replayed (subjects: " + known + ")");
      }
      PreparedEvent prepared{event, {}, {}};
      msgs::StyleDemo& message = prepared.message;
      switch (event.action) {
        case StyleAction::kDemonstration: {
          std::shared_ptr<const LoadedTake> take;
          kinematics::PoseClip clip;
          try {
            take = load_take_file(event.demo.path, options.clip_options);
            clip = slice_clip(take->clip, event.demo.from, event.demo.to, take->source);
          } catch (const InputError& e) {
            throw InputError(event.origin, std::string("style demo: ") + e.what());
          }
          // The node reads a demonstration on the subject's skeleton. Takes of one rig differ in
          // bone offsets between actors (the Bandai styles do), so the same joints suffice: the
          // clip's joint rotations are sent on the subject's skeleton.
          const LoadedTake& own = subject->stream->current_take();
          const kinematics::Skeleton& theirs = take->clip.skeleton;
          if (theirs.joint_names != own.clip.skeleton.joint_names || theirs.parents != own.clip.skeleton.parents ||
              theirs.translation_joint != own.clip.skeleton.translation_joint)
            throw InputError(event.origin, "style demo " + take->source + " (" +
                                               std::to_string(take->layout.joint_count) +
                                               " joints) does not have the joints of subject '" + event.subject +
                                               "' (" + own.source + ", " + std::to_string(own.layout.joint_count) +
                                               " joints): a demonstration must be of the subject's skeleton");
          if (take->layout.skeleton_id != own.layout.skeleton_id && !options.quiet)
            log << "stylecast-sim: " << event.origin << ": style demo " << take->source
                << " has other bone offsets than subject '" << event.subject
                << "': its joint rotations are sent on the subject's skeleton" << std::endl;
          *message.mutable_demonstration() = transport::clip_to_msg(own.layout, clip.poses, clip.frame_time_s);
          std::string name = event.demo.name.empty() ? event.demo.path.stem().string() : event.demo.name;
          if (name.size() > transport::kMaxNameLength) name.resize(transport::kMaxNameLength);
          message.set_style_name(name);
          break;
        }
        case StyleAction::kPreset:
          message.set_preset(event.preset);
          message.set_style_name(event.preset);
          break;
        case StyleAction::kClear: message.mutable_clear(); break;
      }
      message.mutable_header()->set_subject_id(event.subject);
      events.push_back(std::move(prepared));
    }
    std::stable_sort(events.begin(), events.end(),
                     [](const PreparedEvent& a, const PreparedEvent& b) { return a.event.at_s < b.event.at_s; });
  }

  // -------------------------------------------------------------------------------------
  // Publishing

  void publish_skeleton(Subject& subject, SteadyClock::time_point now) {
    const LoadedTake& take = subject.stream->current_take();
    msgs::Skeleton message = transport::skeleton_to_msg(take.clip.skeleton, take.clip.frame_time_s);
    message.mutable_header()->set_subject_id(subject.stream->name());
    *message.mutable_header()->mutable_capture_time() = transport::to_timestamp(now);
    publisher.stamp(subject.skeleton_topic, *message.mutable_header());
    latched.publish(subject.skeleton_topic, message, now);
    subject.published_skeleton_id = take.layout.skeleton_id;
    subject.published_frame_time_s = take.clip.frame_time_s;
  }

  void publish_event(PreparedEvent& prepared, SteadyClock::time_point now) {
    Subject& subject = *find_subject(prepared.event.subject);
    msgs::StyleDemo message = prepared.message;
    *message.mutable_header()->mutable_capture_time() = transport::to_timestamp(prepared.due);
    publisher.stamp(subject.style_topic, *message.mutable_header());
    latched.publish(subject.style_topic, message, now);
    if (!options.quiet) {
      const char* what = prepared.event.action == StyleAction::kDemonstration ? "demonstration"
                         : prepared.event.action == StyleAction::kPreset       ? "preset"
                                                                                 : "clear";
      log << "stylecast-sim: " << subject.style_topic << ": " << what
          << (message.style_name().empty() ? "" : " '" + message.style_name() + "'") << " at "
          << fixed(prepared.event.at_s, 2) << " s (" << prepared.event.origin << ")" << std::endl;
    }
  }

  // Produces the subject's next frame: to the outbox, stamped, faults decided there.
  void produce_frame(Subject& subject, SteadyClock::time_point deadline, SteadyClock::time_point now) {
    SubjectStream& stream = *subject.stream;
    const LoadedTake& take = stream.current_take();
    // A playlist may move on to a take of another skeleton or frame time: say so first.
    if (take.layout.skeleton_id != subject.published_skeleton_id ||
        take.clip.frame_time_s != subject.published_frame_time_s)
      publish_skeleton(subject, now);
    msgs::PoseFrame frame = transport::pose_to_msg(take.layout, take.clip.poses.row(stream.current_row()).transpose(),
                                                   stream.next_frame());
    frame.mutable_header()->set_subject_id(stream.name());
    *frame.mutable_header()->mutable_capture_time() = transport::to_timestamp(deadline);
    publisher.stamp(subject.pose_topic, *frame.mutable_header());
    outbox.submit(subject.pose_topic, std::move(frame), deadline);
    subject.last_frame_index = stream.next_frame();
    subject.clock_minus_index_frames = stream.frame_position(SteadyClock::now()) - static_cast<double>(stream.next_frame());
    ++subject.frames;
    stream.advance();
  }

  void write_fault_records(SteadyClock::time_point origin) {
    for (const FaultRecord& r : outbox.take_records()) {
      if (!fault_log.is_open()) continue;
      nlohmann::json j{{"fault", std::string(to_string(r.fault))}, {"t_s", seconds_between(origin, r.when)}};
      if (!r.subject.empty()) j["subject"] = r.subject;
      if (r.sequence != 0) j["sequence"] = r.sequence;
      if (r.fault != Fault::kPause) j["frame_index"] = r.frame_index;
      if (r.fault == Fault::kSkipped) j["frames"] = r.frames;
      if (!r.detail.empty()) j["detail"] = r.detail;
      fault_log << j.dump() << "\n";
    }
  }

  std::string status_line(SteadyClock::time_point origin, SteadyClock::time_point now, std::uint64_t frames,
                          double fps) const {
    std::ostringstream os;
    os << "stylecast-sim: " << fixed(seconds_between(origin, now), 1) << " s: " << frames << " frames ("
       << fixed(fps, 1) << " fps), " << subjects.size() << " subject" << (subjects.size() == 1 ? "" : "s") << " [";
    constexpr std::size_t kListed = 4;
    for (std::size_t i = 0; i < subjects.size() && i < kListed; ++i) {
      const SubjectStream& s = *subjects[i].stream;
      os << (i ? ", " : "") << s.name();
      if (s.finished()) {
        os << " ended";
      } else {
        os << " frame " << s.next_frame();
        if (s.takes().size() > 1) os << " take " << s.current_take_index() + 1 << "/" << s.takes().size();
      }
    }
    if (subjects.size() > kListed) os << ", ...";
    os << "]; faults: " << outbox.counts().to_text();
    return os.str();
  }

  RunSummary run(const std::atomic<bool>& stop) {
    if (ran) throw std::logic_error("Simulator::run called twice");
    ran = true;
    if (!options.quiet) {
      log << "stylecast-sim: publishing on " << endpoint << " (" << subjects.size() << " subject"
          << (subjects.size() == 1 ? "" : "s") << ", rate " << options.rate << ")" << std::endl;
      for (const Subject& s : subjects) {
        const SubjectStream& stream = *s.stream;
        log << "stylecast-sim:   " << stream.name() << ": " << stream.config().source.string();
        if (stream.takes().size() > 1) log << " (" << stream.takes().size() << " takes)";
        log << ", " << fixed(1.0 / stream.current_take().clip.frame_time_s, 2) << " fps"
            << (stream.config().loop ? ", loop" : "") << std::endl;
      }
    }

    const SteadyClock::time_point origin = SteadyClock::now();
    // time_point::max(): no duration, run until the takes end or a stop request.
    const SteadyClock::time_point end_time =
        options.duration_s ? origin + std::chrono::duration_cast<SteadyClock::duration>(
                                          std::chrono::duration<double>(*options.duration_s))
                           : SteadyClock::time_point::max();
    const PauseSchedule pauses = options.faults.pause_every_s > 0.0
                                     ? PauseSchedule(origin, options.faults.pause_every_s, options.faults.pause_for_s)
                                     : PauseSchedule();
    for (Subject& s : subjects) {
      s.stream->start_clock(origin);
      publish_skeleton(s, origin);
    }
    for (PreparedEvent& e : events) e.due = event_deadline(origin, e.event.at_s, options.rate);

    std::size_t next_event = 0;
    std::optional<std::uint64_t> last_pause;
    const auto status_period =
        std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(options.status_period_s));
    SteadyClock::time_point next_status = origin + status_period;
    std::uint64_t frames_total = 0;
    std::uint64_t frames_at_last_status = 0;
    SteadyClock::time_point last_status = origin;
    double lateness_sum_ms = 0.0;
    double lateness_max_ms = 0.0;
    RunSummary summary;
    summary.end = RunSummary::End::kFinished;

    for (;;) {
      SteadyClock::time_point now = SteadyClock::now();
      if (stop.load()) {
        summary.end = RunSummary::End::kSignal;
        break;
      }
      if (now >= end_time) {
        summary.end = RunSummary::End::kDuration;
        break;
      }

      while (next_event < events.size() && events[next_event].due <= now) publish_event(events[next_event++], now);

      // Frames of all subjects in deadline order, up to now (and not past the end time).
      for (;;) {
        Subject* earliest = nullptr;
        for (Subject& s : subjects)
          if (!s.stream->finished() && (!earliest || s.stream->next_deadline() < earliest->stream->next_deadline()))
            earliest = &s;
        if (earliest == nullptr) break;
        const SteadyClock::time_point deadline = earliest->stream->next_deadline();
        if (deadline > now || deadline >= end_time) break;
        if (const auto pause = pauses.window_at(deadline)) {
          if (last_pause != pause->index) {
            last_pause = pause->index;
            FaultRecord r;
            r.fault = Fault::kPause;
            r.when = pause->start;
            r.detail = fixed(seconds_between(pause->start, pause->end), 3) + " s";
            outbox.record(r);
          }
          const std::uint64_t first = earliest->stream->next_frame();
          const std::uint64_t skipped = earliest->stream->skip_until(pause->end);
          FaultRecord r;
          r.fault = Fault::kSkipped;
          r.when = deadline;
          r.subject = earliest->stream->name();
          r.frame_index = first;
          r.frames = skipped;
          outbox.record(r);
          continue;
        }
        const double lateness_ms = std::chrono::duration<double, std::milli>(now - deadline).count();
        lateness_sum_ms += lateness_ms;
        lateness_max_ms = std::max(lateness_max_ms, lateness_ms);
        produce_frame(*earliest, deadline, now);
        ++frames_total;
      }

      for (Subject& s : subjects)
        if (s.stream->finished() && !s.flushed) {
          outbox.flush(s.pose_topic);
          s.flushed = true;
        }
      for (const transport::Multipart& message : outbox.take_due(now)) publisher.publish_raw(message);
      latched.poll(now);
      write_fault_records(origin);

      if (now >= next_status) {
        const double fps =
            static_cast<double>(frames_total - frames_at_last_status) / seconds_between(last_status, now);
        if (!options.quiet) log << status_line(origin, now, frames_total, fps) << std::endl;
        frames_at_last_status = frames_total;
        last_status = now;
        fault_log.flush();
        while (next_status <= now) next_status += status_period;
      }

      const bool all_finished = std::all_of(subjects.begin(), subjects.end(),
                                            [](const Subject& s) { return s.stream->finished(); });
      if (all_finished && outbox.empty()) break;

      SteadyClock::time_point wake = std::min({outbox.next_due(), latched.next_due(), next_status});
      for (const Subject& s : subjects)
        if (!s.stream->finished()) wake = std::min(wake, s.stream->next_deadline());
      if (next_event < events.size()) wake = std::min(wake, events[next_event].due);
      wake = std::min(wake, end_time);
      // Absolute deadlines: oversleeping delays this frame only, never the ones after it.
      std::this_thread::sleep_until(std::min(wake, SteadyClock::now() + kMaxSleep));
    }

    // What is still held or delayed goes out now: a subscriber should see every frame that
    // was produced (a frame held for a swap is not counted as reordered).
    const SteadyClock::time_point end = SteadyClock::now();
    for (Subject& s : subjects) outbox.flush(s.pose_topic);
    for (const transport::Multipart& message : outbox.take_due(SteadyClock::time_point::max()))
      publisher.publish_raw(message);
    write_fault_records(origin);
    fault_log.flush();
    std::this_thread::sleep_for(kDrainTime);

    summary.endpoint = endpoint;
    summary.elapsed_s = seconds_between(origin, end);
    summary.frames = frames_total;
    summary.pose_messages = outbox.messages_out();
    summary.faults = outbox.counts();
    summary.max_lateness_ms = lateness_max_ms;
    summary.mean_lateness_ms = frames_total ? lateness_sum_ms / static_cast<double>(frames_total) : 0.0;
    for (const Subject& s : subjects) {
      SubjectSummary out;
      out.name = s.stream->name();
      out.frames = s.frames;
      out.last_frame_index = s.last_frame_index;
      out.takes_started = s.stream->takes_started();
      out.takes_skipped = s.stream->takes_skipped();
      out.finished = s.stream->finished();
      out.clock_minus_index_frames = s.clock_minus_index_frames;
      summary.subjects.push_back(out);
    }
    if (!options.summary_json.empty()) write_file_atomically(options.summary_json, summary.to_json());
    log << summary.to_line() << std::endl;
    return summary;
  }
};

Simulator::Simulator(SimOptions options, std::ostream& log) : impl_(std::make_unique<Impl>(std::move(options), log)) {}
Simulator::~Simulator() = default;
const std::string& Simulator::endpoint() const { return impl_->endpoint; }
RunSummary Simulator::run(const std::atomic<bool>& stop) { return impl_->run(stop); }

}  // namespace stylecast::sim
