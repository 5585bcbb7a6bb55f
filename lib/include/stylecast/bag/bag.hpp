#pragma once
// Bags: stylecast topics recorded into MCAP files (mcap.hpp) and read back.
//
// One Schema per message type (encoding "protobuf", data the binary FileDescriptorSet of the
// type's .proto file and its imports, so any MCAP reader can decode it), one Channel per topic
// (message encoding "protobuf"), one Message per wire message received: log time = when the
// recorder received it, publish time = its Header.publish_time, sequence = its
// Header.sequence (truncated to MCAP's 32 bits). The payload is the wire payload, byte for
// byte, so `stylecast bag play` sends exactly what was received.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "stylecast/bag/mcap.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/topic_stats.hpp"

namespace stylecast::bag {

/// The binary FileDescriptorSet of a protocol message type, its imports first.
std::string descriptor_set_of(const google::protobuf::Descriptor& type);

/// One recorded wire message.
struct BagMessage {
  std::string topic;
  std::string type;     ///< full protobuf type name, the wire's second frame
  std::string payload;  ///< the serialized message, as received
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::uint32_t sequence = 0;

  /// [topic][type][payload]: what Publisher::publish_raw sends.
  transport::Multipart frames() const { return {topic, type, payload}; }
};

/// Records wire messages into an MCAP file.
class BagWriter {
 public:
  BagWriter(const std::filesystem::path& path, McapWriterOptions options = {});

  /// Records one received message. Only messages the codec accepts are recorded (a bag holds
  /// the protocol, which a replay then sends again): otherwise the decode failure, nothing written.
  std::optional<transport::DecodeFailure> record(const transport::Multipart& frames, std::uint64_t log_time_ns);
  /// Messages the caller chose not to record (or could not): kept as metadata at close.
  void add_metadata(std::string name, const std::map<std::string, std::string>& values) {
    writer_.add_metadata(std::move(name), values);
  }
  void flush() { writer_.flush(); }
  void close() { writer_.close(); }
  const McapWriteStatistics& statistics() const { return writer_.statistics(); }

 private:
  McapWriter writer_;
  std::map<std::string, std::uint16_t, std::less<>> schema_of_type_;
  std::map<std::string, std::uint16_t, std::less<>> channel_of_topic_;
};

/// Reads a bag's messages in file order (the order they were received in a stylecast bag).
class BagReader {
 public:
  /// Throws InputError naming the file when it is not MCAP.
  explicit BagReader(const std::filesystem::path& path) : reader_(path) {}
  /// The next message; nullopt at the end or at damage (mcap().damage()). Channels whose
  /// schema is not protobuf are skipped (they are not stylecast's).
  std::optional<BagMessage> next();
  const McapReader& mcap() const { return reader_; }

 private:
  McapReader reader_;
};

/// `stylecast bag info`: what a bag holds, per topic.
struct BagTopicInfo {
  std::string topic;
  std::string type;
  std::uint64_t messages = 0;
  std::uint64_t payload_bytes = 0;
  std::uint64_t first_ns = 0, last_ns = 0;  ///< log times
  std::optional<double> rate_hz;           ///< (messages - 1) / (last - first)
  /// Sequence health per publisher, as the recorder received the messages (the
  /// TopicStatistics rules: a gap is what rosbag2 calls messages lost).
  transport::TopicReport report;
  std::uint64_t undecodable = 0;  ///< messages whose payload no longer decodes (a foreign writer)
};

struct BagInfo {
  std::filesystem::path path;
  std::uint64_t file_bytes = 0;
  std::string library;
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::uint64_t first_ns = 0, last_ns = 0;
  bool closed = false;
  std::string damage;  ///< where and why reading stopped early (empty when read whole)
  std::map<std::string, std::map<std::string, std::string>> metadata;
  std::vector<BagTopicInfo> topics;  ///< sorted by topic
};

/// Reads the whole bag. Throws InputError when it is not MCAP; damage is reported, not thrown.
BagInfo read_bag_info(const std::filesystem::path& path);

}  // namespace stylecast::bag
