#include "stylecast/transport/message_summary.hpp"

#include "internal.hpp"
#include "stylecast/common/error.hpp"

#include <algorithm>
#include <cctype>
#include <cstdarg>
#include <cstdio>
#include <ctime>
#include <stdexcept>
#include <variant>

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include "stylecast/transport/time.hpp"

namespace stylecast::transport {
namespace {

using internal::printf_string;
using internal::ull;

std::string hex_id(std::uint64_t id) { return printf_string("0x%016llx", ull(id)); }

// "LENGTH_UNIT_CENTIMETER" -> "centimeter".
std::string enum_word(const std::string& name, std::string_view prefix) {
  std::string out = name.compare(0, prefix.size(), prefix) == 0 ? name.substr(prefix.size()) : name;
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out.empty() ? std::string("(") + std::string(prefix) + "?)" : out;
}

std::string quoted(const std::string& text) { return "\"" + printable_wire_text(text, 64) + "\""; }

std::string milliseconds(const google::protobuf::Duration& duration) {
  if (!is_valid(duration)) return "(invalid)";
  return printf_string("%.1f ms", std::chrono::duration<double, std::milli>(to_nanoseconds(duration)).count());
}

bool is_set(const google::protobuf::Timestamp& t) { return t.seconds() != 0 || t.nanos() != 0; }

// b - a in milliseconds, for two wall-clock stamps of the same message.
double milliseconds_between(const google::protobuf::Timestamp& a, const google::protobuf::Timestamp& b) {
  return std::chrono::duration<double, std::milli>(to_system_time(b) - to_system_time(a)).count();
}

// "[1.0000 0.0000 0.0000 0.0000 | 0.9987 ...] (152 values)": the first `max_values` values,
// grouped by `group` (4 for quaternions, 3 for positions).
template <typename Values>
std::string values_text(const Values& values, int group, std::size_t max_values, const char* format) {
  std::string out = "[";
  const std::size_t n = static_cast<std::size_t>(values.size());
  const std::size_t shown = std::min(n, max_values);
  for (std::size_t i = 0; i < shown; ++i) {
    if (i > 0) out += (i % static_cast<std::size_t>(group) == 0) ? " | " : " ";
    out += printf_string(format, values[static_cast<int>(i)]);
  }
  if (shown < n) out += shown > 0 ? " ..." : "...";
  out += printf_string("] (%zu values)", n);
  return out;
}

std::string vector_text(const msgs::Vector3& v) { return printf_string("(%.3f, %.3f, %.3f)", v.x(), v.y(), v.z()); }

std::string header_text(const std::string& topic, const google::protobuf::Message& message, const msgs::Header& h,
                        const SummaryOptions& options) {
  std::string out = topic + "  " + message.GetDescriptor()->name() + printf_string("  seq %llu", ull(h.sequence())) +
                    "  from " + (h.publisher_id().empty() ? std::string("(no publisher_id)") : h.publisher_id());
  if (!h.subject_id().empty()) out += "  subject " + h.subject_id();
  out += "\n  captured " + format_timestamp(h.capture_time());
  const bool stamps_valid = is_valid(h.capture_time()) && is_valid(h.publish_time());
  if (stamps_valid && is_set(h.capture_time()) && is_set(h.publish_time()))
    out += printf_string("  published %+.1f ms", milliseconds_between(h.capture_time(), h.publish_time()));
  else
    out += "  published " + format_timestamp(h.publish_time());
  if (options.receive_time && is_valid(h.publish_time()) && is_set(h.publish_time()))
    out += printf_string(
        "  age %.1f ms",
        std::chrono::duration<double, std::milli>(*options.receive_time - to_system_time(h.publish_time())).count());
  return out + "\n";
}

std::string clip_text(const msgs::PoseClip& clip, std::size_t max_values) {
  std::string out = printf_string("%u frames x %u joints  frame_time %.3f ms", clip.frame_count(), clip.joint_count(),
                                  clip.frame_time_s() * 1e3);
  if (clip.frame_time_s() > 0) out += printf_string(" (%.2f fps)", 1.0 / clip.frame_time_s());
  out += "  skeleton " + hex_id(clip.skeleton_id()) + "\n";
  out += "  root_positions " + values_text(clip.root_positions(), 3, std::min<std::size_t>(max_values, 6), "%.3f") + "\n";
  out += "  rotations_wxyz " + values_text(clip.rotations_wxyz(), 4, max_values, "%.4f") + "\n";
  return out;
}

std::string style_text(const msgs::StyleState& style) {
  std::string out = enum_word(msgs::StyleSource_Name(style.source()), "STYLE_SOURCE_");
  if (!style.name().empty()) out += " " + quoted(style.name());
  if (!style.request_publisher_id().empty() || style.request_sequence() != 0)
    out += " (request " + style.request_publisher_id() + printf_string(" #%llu)", ull(style.request_sequence()));
  return out;
}

std::string latency_text(const msgs::LatencyStats& latency) {
  if (latency.sample_count() == 0) return "no samples";
  return "p50 " + milliseconds(latency.p50()) + ", p90 " + milliseconds(latency.p90()) + ", p99 " +
         milliseconds(latency.p99()) + ", max " + milliseconds(latency.max()) +
         printf_string(" (n=%llu)", ull(latency.sample_count()));
}

std::string rejects_text(const google::protobuf::RepeatedPtrField<msgs::RejectCount>& rejects) {
  std::string out;
  for (const msgs::RejectCount& r : rejects) {
    if (!out.empty()) out += ", ";
    out += enum_word(msgs::RejectReason_Name(r.reason()), "REJECT_REASON_") + printf_string(" %llu", ull(r.count()));
  }
  return out.empty() ? std::string("none") : out;
}

std::string body_text(const msgs::PoseFrame& m, const SummaryOptions& o) {
  return printf_string("  frame %llu  skeleton ", ull(m.frame_index())) + hex_id(m.skeleton_id()) +
         printf_string("  %u joints\n", m.joint_count()) + "  root_position " + vector_text(m.root_position()) +
         "\n  rotations_wxyz " + values_text(m.rotations_wxyz(), 4, o.max_values, "%.4f") + "\n";
}

std::string body_text(const msgs::Skeleton& m, const SummaryOptions& o) {
  std::string out = "  stable_id " + hex_id(m.stable_id()) + printf_string("  %d joints", m.joints_size()) +
                    "  unit " + enum_word(msgs::LengthUnit_Name(m.length_unit()), "LENGTH_UNIT_") + "  up " +
                    enum_word(msgs::UpAxis_Name(m.up_axis()), "UP_AXIS_") +
                    printf_string("  frame_time %.3f ms", m.frame_time_s() * 1e3);
  if (m.frame_time_s() > 0) out += printf_string(" (%.2f fps)", 1.0 / m.frame_time_s());
  out += printf_string("\n  translation_joint %d", m.translation_joint());
  if (m.translation_joint() >= 0 && m.translation_joint() < m.joints_size())
    out += " (" + printable_wire_text(m.joints(m.translation_joint()).name(), 64) + ")";
  out += "  joints";
  const int shown = std::min(m.joints_size(), static_cast<int>(std::max<std::size_t>(o.max_values, 1)));
  for (int j = 0; j < shown; ++j) out += (j == 0 ? " " : ", ") + printable_wire_text(m.joints(j).name(), 64);
  if (shown < m.joints_size()) out += ", ...";
  return out + "\n";
}

std::string body_text(const msgs::StyleDemo& m, const SummaryOptions& o) {
  std::string out = "  style_name " + quoted(m.style_name()) + "  request ";
  switch (m.request_case()) {
    case msgs::StyleDemo::kDemonstration:
      return out + "demonstration: " + clip_text(m.demonstration(), o.max_values);
    case msgs::StyleDemo::kPreset:
      return out + "preset " + quoted(m.preset()) + "\n";
    case msgs::StyleDemo::kClear:
      return out + "clear\n";
    case msgs::StyleDemo::REQUEST_NOT_SET:
      break;
  }
  return out + "(none)\n";
}

std::string body_text(const msgs::PredictedWindow& m, const SummaryOptions& o) {
  return printf_string("  first_frame %llu at ", ull(m.first_frame_index())) + format_timestamp(m.first_frame_time()) +
         "  " + clip_text(m.frames(), o.max_values) + "  joint_positions " +
         values_text(m.joint_positions(), 3, std::min<std::size_t>(o.max_values, 6), "%.3f") + "\n  model " +
         quoted(m.model_id()) + "  style " + style_text(m.style()) + "  compute_latency " +
         milliseconds(m.compute_latency()) + "\n";
}

std::string body_text(const msgs::NodeStatus& m, const SummaryOptions& o) {
  std::string out = "  model " + quoted(m.model_id()) + "  started " + format_timestamp(m.start_time()) +
                    printf_string("  %d subjects", m.subjects_size()) + "  compute_latency " +
                    latency_text(m.compute_latency()) + "\n";
  const int shown = std::min(m.subjects_size(), static_cast<int>(std::max<std::size_t>(o.max_values, 1)));
  for (int i = 0; i < shown; ++i) {
    const msgs::SubjectStatus& s = m.subjects(i);
    out += "  " + printable_wire_text(s.subject_id(), 64) +
           printf_string(": frames_in %llu  windows_out %llu  rejected ", ull(s.frames_in()), ull(s.windows_out())) +
           rejects_text(s.rejected()) + "  style " + style_text(s.current_style()) + "  latency " +
           latency_text(s.compute_latency()) + "\n";
  }
  if (shown < m.subjects_size()) out += printf_string("  ... %d more subjects\n", m.subjects_size() - shown);
  if (m.unattributed_rejected_size() > 0) out += "  unattributed rejected: " + rejects_text(m.unattributed_rejected()) + "\n";
  if (m.shard_count() > 1) {
    out += printf_string("  shard %u/%u: %u other shard(s) heard, %llu other-shard message(s), %llu unserved subject(s)",
                         m.shard_index(), m.shard_count(), m.peer_shards_heard(), ull(m.other_shard_messages()),
                         ull(m.unserved_subject_count()));
    const int listed = std::min(m.unserved_subjects_size(), static_cast<int>(std::max<std::size_t>(o.max_values, 1)));
    for (int i = 0; i < listed; ++i) out += (i == 0 ? ": " : ", ") + printable_wire_text(m.unserved_subjects(i), 64);
    if (listed < m.unserved_subjects_size()) out += ", ...";
    out += "\n";
  }
  if (m.has_auth()) {  // a node with CURVE on: who its authenticator let in and whom it refused
    const msgs::AuthStatus& a = m.auth();
    const std::string subscribers_allowed =
        a.allowed_subscribers() > 0 ? printf_string("%u allowed", a.allowed_subscribers()) : "any CURVE client";
    out += printf_string("  auth: publishers %llu accepted, %llu rejected (%u allowed)  subscribers %llu accepted, "
                         "%llu rejected (",
                         ull(a.publishers_accepted()), ull(a.publishers_rejected()), a.allowed_publishers(),
                         ull(a.subscribers_accepted()), ull(a.subscribers_rejected())) +
           subscribers_allowed + ")\n";
    if (a.publisher_handshake_failures() > 0 || a.subscriber_handshake_failures() > 0)
      out += printf_string("  failed handshakes (refusals included): publishers %llu  subscribers %llu\n",
                           ull(a.publisher_handshake_failures()), ull(a.subscriber_handshake_failures()));
    if (!a.last_rejected_key().empty() || !a.last_rejected_reason().empty())
      out += "  last rejected: key " + printable_wire_text(a.last_rejected_key(), 64) + " from " +
             printable_wire_text(a.last_rejected_address(), 64) + ": " + printable_wire_text(a.last_rejected_reason(), 120) +
             "\n";
  }
  return out;
}

}  // namespace

std::string summarize(const Envelope& envelope, const SummaryOptions& options) {
  return std::visit(
      [&](const auto& message) {
        std::string out = header_text(to_string(envelope.topic), message, message.header(), options) +
                          body_text(message, options);
        if (options.full) {
          std::string text;
          google::protobuf::TextFormat::PrintToString(message, &text);
          out += text;
        }
        return out;
      },
      envelope.message);
}

std::string summarize(const DecodeFailure& failure) {
  return printable_wire_text(failure.topic, 64) + "  REJECTED " + std::string(to_string(failure.error)) + ": " +
         failure.message;
}

std::string message_to_json(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;    // the names of the .proto files, as everywhere else
  options.always_print_primitive_fields = true;  // frame_index 0 is a value, not an absence
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(message, &out, options);
  if (!status.ok())
    throw InputError(message.GetDescriptor()->full_name(), "cannot render as JSON: " + status.ToString());
  return out;
}

std::string format_timestamp(const google::protobuf::Timestamp& timestamp) {
  if (!is_set(timestamp)) return "(unset)";
  const auto seconds = static_cast<std::time_t>(timestamp.seconds());
  std::tm utc{};
  char date[32];
  if (!is_valid(timestamp) || gmtime_r(&seconds, &utc) == nullptr ||
      std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%S", &utc) == 0)
    return printf_string("(invalid: %lld s, %d ns)", static_cast<long long>(timestamp.seconds()), timestamp.nanos());
  return printf_string("%s.%03dZ", date, timestamp.nanos() / 1'000'000);
}

std::string printable_wire_text(std::string_view text, std::size_t max_chars) {
  if (text.empty()) return "(empty)";
  std::string out;
  for (const char c : text.substr(0, max_chars)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  if (text.size() > max_chars) out += "...";
  return out;
}

}  // namespace stylecast::transport
