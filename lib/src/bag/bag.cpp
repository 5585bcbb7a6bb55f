#include "stylecast/bag/bag.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/util/time_util.h>

#include <algorithm>
#include <functional>
#include <set>

namespace stylecast::bag {

namespace tr = stylecast::transport;

std::string descriptor_set_of(const google::protobuf::Descriptor& type) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> added;
  // Imports before the files that use them, each file once.
  std::function<void(const google::protobuf::FileDescriptor*)> add = [&](const google::protobuf::FileDescriptor* f) {
    if (!added.insert(f->name()).second) return;
    for (int i = 0; i < f->dependency_count(); ++i) add(f->dependency(i));
    f->CopyTo(set.add_file());
  };
  add(type.file());
  return set.SerializeAsString();
}

namespace {

std::uint64_t to_ns(const google::protobuf::Timestamp& t) {
  const std::int64_t ns = google::protobuf::util::TimeUtil::TimestampToNanoseconds(t);
  return ns > 0 ? static_cast<std::uint64_t>(ns) : 0;
}

}  // namespace

BagWriter::BagWriter(const std::filesystem::path& path, McapWriterOptions options) : writer_(path, std::move(options)) {}

std::optional<tr::DecodeFailure> BagWriter::record(const tr::Multipart& frames, std::uint64_t log_time_ns) {
  auto decoded = tr::decode(frames);
  if (!decoded) return decoded.error();
  const std::string& topic = frames[0];
  const std::string& type = frames[1];
  auto channel = channel_of_topic_.find(topic);
  if (channel == channel_of_topic_.end()) {
    auto schema = schema_of_type_.find(type);
    if (schema == schema_of_type_.end()) {
      const auto* descriptor = google::protobuf::DescriptorPool::generated_pool()->FindMessageTypeByName(type);
      // decode() accepted the type name, so the generated pool knows it.
      schema = schema_of_type_.emplace(type, writer_.add_schema(type, "protobuf", descriptor_set_of(*descriptor))).first;
    }
    channel = channel_of_topic_.emplace(topic, writer_.add_channel(schema->second, topic, "protobuf")).first;
  }
  const msgs::Header& header = tr::header_of(decoded->message);
  const std::uint64_t publish_ns = header.has_publish_time() ? to_ns(header.publish_time()) : log_time_ns;
  writer_.write(channel->second, static_cast<std::uint32_t>(header.sequence()), log_time_ns,
                publish_ns == 0 ? log_time_ns : publish_ns, frames[2]);
  return std::nullopt;
}

std::optional<BagMessage> BagReader::next() {
  while (auto m = reader_.next()) {
    const McapChannel* channel = reader_.channel(m->channel_id);
    const McapSchema* schema = channel == nullptr ? nullptr : reader_.schema_of(*channel);
    if (schema == nullptr || schema->encoding != "protobuf" || channel->message_encoding != "protobuf") continue;
    return BagMessage{channel->topic, schema->name, std::move(m->data), m->log_time_ns, m->publish_time_ns, m->sequence};
  }
  return std::nullopt;
}

BagInfo read_bag_info(const std::filesystem::path& path) {
  BagReader reader(path);
  BagInfo info;
  info.path = path;
  tr::TopicStatistics stats;
  std::map<std::string, BagTopicInfo> topics;
  std::map<std::string, std::uint64_t> last_fed;  // TopicStatistics wants non-decreasing times per topic
  while (auto m = reader.next()) {
    BagTopicInfo& t = topics[m->topic];
    if (t.messages == 0) {
      t.topic = m->topic;
      t.type = m->type;
      t.first_ns = m->log_time_ns;
    }
    ++t.messages;
    t.payload_bytes += m->payload.size();
    t.first_ns = std::min(t.first_ns, m->log_time_ns);
    t.last_ns = std::max(t.last_ns, m->log_time_ns);
    if (info.messages == 0) info.first_ns = m->log_time_ns;
    ++info.messages;
    info.first_ns = std::min(info.first_ns, m->log_time_ns);
    info.last_ns = std::max(info.last_ns, m->log_time_ns);
    auto decoded = tr::decode(m->frames());
    if (!decoded) {
      ++t.undecodable;
      continue;
    }
    std::uint64_t& fed = last_fed[m->topic];
    fed = std::max(fed, m->log_time_ns);
    stats.feed(*decoded, tr::TopicStatistics::Clock::time_point(std::chrono::nanoseconds(fed)));
  }
  const McapReader& mcap = reader.mcap();
  info.file_bytes = mcap.file_bytes();
  info.library = mcap.library();
  info.chunks = mcap.chunks();
  info.closed = mcap.closed();
  info.damage = mcap.damage();
  info.metadata = mcap.metadata();
  for (auto& [name, t] : topics) {
    if (t.messages > 1 && t.last_ns > t.first_ns)
      t.rate_hz = static_cast<double>(t.messages - 1) / (static_cast<double>(t.last_ns - t.first_ns) * 1e-9);
    if (auto report = stats.report(name)) t.report = std::move(*report);
    info.topics.push_back(std::move(t));
  }
  return info;
}

}  // namespace stylecast::bag
