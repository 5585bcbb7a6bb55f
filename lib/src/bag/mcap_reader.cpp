#include <zstd.h>

#include <cerrno>
#include <cstring>

#include "mcap_records.hpp"
#include "stylecast/bag/mcap.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::bag {

namespace {

std::string opcode_name(std::uint8_t op) {
  switch (op) {
    case mcap::kHeader: return "Header";
    case mcap::kFooter: return "Footer";
    case mcap::kSchema: return "Schema";
    case mcap::kChannel: return "Channel";
    case mcap::kMessage: return "Message";
    case mcap::kChunk: return "Chunk";
    case mcap::kMessageIndex: return "Message Index";
    case mcap::kChunkIndex: return "Chunk Index";
    case mcap::kAttachment: return "Attachment";
    case mcap::kAttachmentIndex: return "Attachment Index";
    case mcap::kStatistics: return "Statistics";
    case mcap::kMetadata: return "Metadata";
    case mcap::kMetadataIndex: return "Metadata Index";
    case mcap::kSummaryOffset: return "Summary Offset";
    case mcap::kDataEnd: return "Data End";
    default: return "opcode 0x" + [&] {
      char hex[3];
      std::snprintf(hex, sizeof hex, "%02x", op);
      return std::string(hex);
    }();
  }
}

}  // namespace

McapReader::McapReader(const std::filesystem::path& path) : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw InputError(path.string(), std::string("cannot open: ") + std::strerror(errno));
  std::error_code ec;
  file_bytes_ = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path.string(), "cannot read its size: " + ec.message());
  char magic[sizeof mcap::kMagic];
  if (!in_.read(magic, sizeof magic) || std::memcmp(magic, mcap::kMagic, sizeof magic) != 0)
    throw InputError(path.string(), "not an MCAP file (no MCAP magic at its start)");
  position_ = sizeof magic;
  data_crc_ = mcap::crc32_of(0, std::string_view(magic, sizeof magic));
  // The Header: the first record.
  char prefix[mcap::kRecordPrefixBytes];
  if (!in_.read(prefix, sizeof prefix) || static_cast<std::uint8_t>(prefix[0]) != mcap::kHeader)
    throw InputError(path.string(), "byte 8: expected the Header record");
  std::uint64_t length = 0;
  mcap::Cursor(std::string_view(prefix + 1, 8)).u64(length);
  if (length > kMaxMcapRecordBytes || length > file_bytes_ - position_ - sizeof prefix)
    throw InputError(path.string(), "byte 8: Header record of " + std::to_string(length) + " bytes, beyond the file");
  std::string content(length, '\0');
  in_.read(content.data(), static_cast<std::streamsize>(length));
  mcap::Cursor c(content);
  if (!in_ || !c.string(profile_) || !c.string(library_)) throw InputError(path.string(), "byte 8: malformed Header record");
  data_crc_ = mcap::crc32_of(mcap::crc32_of(data_crc_, std::string_view(prefix, sizeof prefix)), content);
  position_ += sizeof prefix + length;
}

const McapChannel* McapReader::channel(std::uint16_t id) const {
  const auto it = channels_.find(id);
  return it == channels_.end() ? nullptr : &it->second;
}

const McapSchema* McapReader::schema_of(const McapChannel& channel) const {
  const auto it = schemas_.find(channel.schema_id);
  return it == schemas_.end() ? nullptr : &it->second;
}

void McapReader::stop(std::uint64_t at, const std::string& why) {
  damage_ = "byte " + std::to_string(at) + ": " + why;
  ended_ = true;
}

std::optional<McapMessage> McapReader::next() {
  while (true) {
    if (pending_next_ < pending_.size()) return std::move(pending_[pending_next_++]);
    pending_.clear();
    pending_next_ = 0;
    if (ended_ || !read_top_record()) return std::nullopt;
  }
}

bool McapReader::read_top_record() {
  const std::uint64_t at = position_;
  if (file_bytes_ - position_ == 0) {
    if (!in_summary_) stop(at, "the file ends without a Data End record: the recording was not closed");
    else stop(at, "the file ends without a Footer: the recording was not closed");
    return false;
  }
  if (file_bytes_ - position_ < mcap::kRecordPrefixBytes) {
    stop(at, "the file ends in the middle of a record: the recording was not closed");
    return false;
  }
  char prefix[mcap::kRecordPrefixBytes];
  in_.read(prefix, sizeof prefix);
  const auto op = static_cast<std::uint8_t>(prefix[0]);
  std::uint64_t length = 0;
  mcap::Cursor(std::string_view(prefix + 1, 8)).u64(length);
  const std::uint64_t left = file_bytes_ - position_ - sizeof prefix;
  if (length > left) {
    stop(at, opcode_name(op) + " record of " + std::to_string(length) + " bytes, but the file ends " +
                 std::to_string(left) + " bytes later: the recording was not closed");
    return false;
  }
  if (length > kMaxMcapRecordBytes) {
    stop(at, opcode_name(op) + " record of " + std::to_string(length) + " bytes, more than the " +
                 std::to_string(kMaxMcapRecordBytes) + " this reader takes");
    return false;
  }
  std::string content(length, '\0');
  if (!in_.read(content.data(), static_cast<std::streamsize>(length))) {
    stop(at, "read failed");
    return false;
  }
  position_ += sizeof prefix + length;
  if (op == mcap::kFooter) {
    char magic[sizeof mcap::kMagic];
    if (file_bytes_ - position_ == sizeof magic && in_.read(magic, sizeof magic) &&
        std::memcmp(magic, mcap::kMagic, sizeof magic) == 0) {
      closed_ = true;
      ended_ = true;
      return false;
    }
    stop(position_, "the Footer is not followed by the closing magic at the end of the file");
    return false;
  }
  if (in_summary_) return true;  // the summary repeats what the data section held
  if (op == mcap::kDataEnd) {
    std::uint32_t crc = 0;
    if (!mcap::Cursor(content).u32(crc)) {
      stop(at, "malformed Data End record");
      return false;
    }
    if (crc != 0 && crc != data_crc_) {
      stop(at, "the data section's CRC-32 does not match (the file was changed after it was written)");
      return false;
    }
    in_summary_ = true;
    return true;
  }
  data_crc_ = mcap::crc32_of(mcap::crc32_of(data_crc_, std::string_view(prefix, sizeof prefix)), content);
  if (op == mcap::kChunk) return take_chunk(content, at);
  return take_inner(op, content, at);
}

bool McapReader::take_chunk(const std::string& content, std::uint64_t at) {
  mcap::Cursor c(content);
  std::uint64_t start = 0, end = 0, uncompressed_size = 0, records_size = 0;
  std::uint32_t crc = 0;
  std::string compression;
  if (!c.u64(start) || !c.u64(end) || !c.u64(uncompressed_size) || !c.u32(crc) || !c.string(compression) ||
      !c.u64(records_size) || records_size != c.left()) {
    stop(at, "malformed Chunk record");
    return false;
  }
  if (uncompressed_size > kMaxMcapRecordBytes) {
    stop(at, "Chunk of " + std::to_string(uncompressed_size) + " uncompressed bytes, more than this reader takes");
    return false;
  }
  const std::string_view records = c.rest();
  std::string inflated;
  if (compression == "zstd") {
    // The frame states its own size (ZSTD_compress writes it): a chunk claiming another is
    // damaged, and is refused before the buffer is allocated.
    const unsigned long long framed = ZSTD_getFrameContentSize(records.data(), records.size());
    if (framed == ZSTD_CONTENTSIZE_ERROR || (framed != ZSTD_CONTENTSIZE_UNKNOWN && framed != uncompressed_size)) {
      stop(at, "Chunk whose zstd frame does not hold its uncompressed_size of " + std::to_string(uncompressed_size) +
                   " bytes");
      return false;
    }
    inflated.resize(uncompressed_size);
    const std::size_t n = ZSTD_decompress(inflated.data(), inflated.size(), records.data(), records.size());
    if (ZSTD_isError(n) != 0 || n != uncompressed_size) {
      stop(at, std::string("Chunk does not decompress: ") +
                   (ZSTD_isError(n) != 0 ? ZSTD_getErrorName(n) : "wrong uncompressed size"));
      return false;
    }
  } else if (compression.empty()) {
    if (records.size() != uncompressed_size) {
      stop(at, "uncompressed Chunk whose size disagrees with its uncompressed_size");
      return false;
    }
    inflated.assign(records);
  } else {
    stop(at, "Chunk compressed with '" + compression + "': this reader takes zstd or none");
    return false;
  }
  if (crc != 0 && mcap::crc32_of(0, inflated) != crc) {
    stop(at, "Chunk whose records do not match their CRC-32");
    return false;
  }
  ++chunks_;
  const std::string_view all(inflated);
  std::size_t offset = 0;
  while (offset < all.size()) {
    mcap::Cursor prefix(all.substr(offset, mcap::kRecordPrefixBytes));
    std::uint8_t op = 0;
    std::uint64_t length = 0;
    if (!prefix.u8(op) || !prefix.u64(length) || length > all.size() - offset - mcap::kRecordPrefixBytes) {
      pending_.clear();
      stop(at, "Chunk with a record cut short inside it");
      return false;
    }
    offset += mcap::kRecordPrefixBytes;
    if (!take_inner(op, all.substr(offset, length), at)) {
      pending_.clear();
      return false;
    }
    offset += length;
  }
  return true;
}

bool McapReader::take_inner(std::uint8_t op, std::string_view content, std::uint64_t at) {
  mcap::Cursor c(content);
  switch (op) {
    case mcap::kSchema: {
      McapSchema s;
      if (!c.u16(s.id) || !c.string(s.name) || !c.string(s.encoding) || !c.string(s.data)) break;
      if (s.id != 0) schemas_[s.id] = std::move(s);
      return true;
    }
    case mcap::kChannel: {
      McapChannel ch;
      if (!c.u16(ch.id) || !c.u16(ch.schema_id) || !c.string(ch.topic) || !c.string(ch.message_encoding) ||
          !c.string_map(ch.metadata))
        break;
      if (ch.schema_id != 0 && schemas_.count(ch.schema_id) == 0) {
        stop(at, "Channel " + std::to_string(ch.id) + " on schema " + std::to_string(ch.schema_id) +
                     ", which no earlier record defines");
        return false;
      }
      channels_[ch.id] = std::move(ch);
      return true;
    }
    case mcap::kMessage: {
      McapMessage m;
      if (!c.u16(m.channel_id) || !c.u32(m.sequence) || !c.u64(m.log_time_ns) || !c.u64(m.publish_time_ns)) break;
      if (channels_.count(m.channel_id) == 0) {
        stop(at, "Message on channel " + std::to_string(m.channel_id) + ", which no earlier record defines");
        return false;
      }
      m.data.assign(c.rest());
      pending_.push_back(std::move(m));
      return true;
    }
    case mcap::kMetadata: {
      std::string name;
      std::map<std::string, std::string> values;
      if (!c.string(name) || !c.string_map(values)) break;
      metadata_[name] = std::move(values);
      return true;
    }
    case mcap::kHeader:
      stop(at, "a second Header record");
      return false;
    default:
      return true;  // indexes, attachments, records of later versions: not needed to read messages
  }
  stop(at, "malformed " + opcode_name(op) + " record");
  return false;
}

}  // namespace stylecast::bag
