// libFuzzer target: the wire codec (transport/codec.hpp) on every message type, multipart
// framing included, and what a subscriber does with a message it accepts.
//
// Input: the record format of tests/integration/transport_sample_writer.cpp, so its output is
// a seed as it is: records of  u32 frame_count, then per frame u32 byte_count + bytes
// (little-endian). Read leniently (counts are clipped to what is left), so any byte string is
// a list of multipart messages; each one is decoded on its own.
//
// Contract: decode() never throws or crashes, on any frames. For an accepted message:
//   - with a payload limit below its size it is rejected as kOversize (the size check comes
//     before parsing), with a limit above it gives the same result;
//   - summaries (stylecast topic echo) and the JSON form render without throwing;
//   - encode() of it decodes again to the same message (deterministic serialization);
//   - the conversions a node applies (skeleton_from_msg, pose_from_msg, clip_from_msg,
//     window_from_msg) accept it against its own layout: decode and conversion agree;
//   - the 3-D scene of `stylecast view` (view/scene.hpp) takes it, after the input's earlier
//     messages (a skeleton, then poses and windows of it), without throwing, and what it
//     builds serializes.
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <variant>

#include "fuzz_support.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/message_summary.hpp"
#include "stylecast/view/scene.hpp"

namespace {

namespace tr = stylecast::transport;
using stylecast::fuzz::contract_broken;

constexpr std::size_t kMaxFrames = 8;     // 3 is valid; a few more exercise kFrameCount
constexpr std::size_t kMaxRecords = 16;
constexpr std::size_t kSmallLimit = 256;  // payload limit of the kOversize check

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  bool done() const { return p_ == end_; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4 && p_ != end_; ++i) v |= static_cast<std::uint32_t>(*p_++) << (8 * i);
    return v;
  }
  std::string bytes(std::uint32_t count) {
    const std::size_t n = std::min<std::size_t>(count, static_cast<std::size_t>(end_ - p_));
    std::string out(reinterpret_cast<const char*>(p_), n);
    p_ += n;
    return out;
  }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
};

std::string deterministic_bytes(const google::protobuf::Message& message) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    message.SerializeToCodedStream(&coded);
  }
  return out;
}

const google::protobuf::Message& as_message(const tr::AnyMessage& any) {
  return std::visit([](const auto& m) -> const google::protobuf::Message& { return m; }, any);
}

template <typename R>
void expect_converts(const R& result, const char* conversion) {
  if (!result) contract_broken("fuzz_codec", std::string(conversion) + " rejects a decoded message: " + result.error().message);
}

void check_conversions(const tr::AnyMessage& any) {
  if (const auto* skeleton = std::get_if<stylecast::msgs::Skeleton>(&any)) {
    expect_converts(tr::skeleton_from_msg(*skeleton), "skeleton_from_msg");
  } else if (const auto* pose = std::get_if<stylecast::msgs::PoseFrame>(&any)) {
    expect_converts(tr::pose_from_msg({pose->skeleton_id(), static_cast<int>(pose->joint_count())}, *pose),
                    "pose_from_msg");
  } else if (const auto* demo = std::get_if<stylecast::msgs::StyleDemo>(&any)) {
    if (demo->has_demonstration()) {
      const auto& clip = demo->demonstration();
      expect_converts(tr::clip_from_msg({clip.skeleton_id(), static_cast<int>(clip.joint_count())}, clip),
                      "clip_from_msg");
    }
  } else if (const auto* window = std::get_if<stylecast::msgs::PredictedWindow>(&any)) {
    const auto& clip = window->frames();
    expect_converts(tr::window_from_msg({clip.skeleton_id(), static_cast<int>(clip.joint_count())}, *window),
                    "window_from_msg");
  }
}

void check_accepted(const tr::Multipart& frames, const tr::Envelope& envelope) {
  const google::protobuf::Message& message = as_message(envelope.message);

  tr::DecodeOptions small;
  small.max_payload_bytes = kSmallLimit;
  const auto limited = tr::decode(frames, small);
  if (frames[2].size() > kSmallLimit) {
    if (limited || limited.error().error != tr::DecodeError::kOversize)
      contract_broken("fuzz_codec", "a payload over max_payload_bytes is not rejected as oversize");
  } else if (!limited || deterministic_bytes(as_message(limited->message)) != deterministic_bytes(message)) {
    contract_broken("fuzz_codec", "a payload under max_payload_bytes decodes differently with that limit");
  }

  tr::SummaryOptions full;
  full.full = true;
  (void)tr::summarize(envelope);
  (void)tr::summarize(envelope, full);
  try {
    (void)tr::message_to_json(message);
  } catch (const std::exception& e) {
    contract_broken("fuzz_codec", std::string("message_to_json of a decoded message throws: ") + e.what());
  }

  const auto again = tr::decode(tr::encode(tr::to_string(envelope.topic), message));
  if (!again) contract_broken("fuzz_codec", "a decoded message, encoded again, is rejected: " + again.error().message);
  if (!(again->topic == envelope.topic) || deterministic_bytes(as_message(again->message)) != deterministic_bytes(message))
    contract_broken("fuzz_codec", "encode() -> decode() changes the message");

  check_conversions(envelope.message);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  stylecast::view::SceneOptions scene_options;
  scene_options.score_period = std::chrono::milliseconds(0);
  stylecast::view::SceneBuilder scene(scene_options);
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t record = 0; record < kMaxRecords && !in.done(); ++record) {
    tr::Multipart frames(std::min<std::size_t>(in.u32(), kMaxFrames));
    for (std::string& frame : frames) frame = in.bytes(in.u32());
    const auto decoded = tr::decode(frames);
    if (decoded) {
      check_accepted(frames, *decoded);
      try {
        const auto update = scene.add(*decoded, start + std::chrono::milliseconds(33 * record), record);
        if (update && update->SerializeAsString().empty() && update->entities_size() > 0)
          contract_broken("fuzz_codec", "a scene update with entities serializes to nothing");
      } catch (const std::exception& e) {
        contract_broken("fuzz_codec", std::string("the view's scene threw: ") + e.what());
      }
    } else {
      (void)tr::summarize(decoded.error());  // the log line of a rejection
    }
  }
  return 0;
}
