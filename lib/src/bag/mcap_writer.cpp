#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "mcap_records.hpp"
#include "stylecast/bag/mcap.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::bag {

std::string_view to_string(Compression compression) { return compression == Compression::kZstd ? "zstd" : ""; }

McapWriter::McapWriter(const std::filesystem::path& path, McapWriterOptions options)
    : path_(path), options_(std::move(options)) {
  if (options_.chunk_bytes == 0 || options_.chunk_duration_ns == 0)
    throw std::invalid_argument("McapWriter: chunk_bytes and chunk_duration_ns must be positive");
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw InputError(path.string(), std::string("cannot create: ") + std::strerror(errno));
  mcap::Fields header;
  header.string(options_.profile).string(options_.library);
  write_bytes(std::string_view(mcap::kMagic, sizeof mcap::kMagic));
  write_bytes(mcap::record(mcap::kHeader, header.str()));
  flush();
}

McapWriter::~McapWriter() {
  try {
    close();
  } catch (...) {
    if (file_ != nullptr) std::fclose(file_);
  }
}

void McapWriter::write_bytes(std::string_view bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
    throw InputError(path_.string(), std::string("write failed: ") + std::strerror(errno));
  stats_.bytes_written += bytes.size();
  if (summary_start_ == 0) data_crc_ = mcap::crc32_of(data_crc_, bytes);
  summary_crc_ = summary_start_ == 0 ? 0 : mcap::crc32_of(summary_crc_, bytes);
}

std::uint16_t McapWriter::add_schema(std::string name, std::string encoding, std::string data) {
  if (schemas_.size() >= 0xfffe) throw std::invalid_argument("McapWriter: more than 65534 schemas");
  McapSchema s{static_cast<std::uint16_t>(schemas_.size() + 1), std::move(name), std::move(encoding), std::move(data)};
  mcap::Fields f;
  f.u16(s.id).string(s.name).string(s.encoding).string(s.data);
  chunk_ += mcap::record(mcap::kSchema, f.str());
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                                      std::map<std::string, std::string> metadata) {
  if (schema_id == 0 || schema_id > schemas_.size())
    throw std::invalid_argument("McapWriter: channel on unknown schema " + std::to_string(schema_id));
  if (channels_.size() >= 0xffff) throw std::invalid_argument("McapWriter: more than 65535 channels");
  McapChannel c{static_cast<std::uint16_t>(channels_.size()), schema_id, std::move(topic), std::move(message_encoding),
                std::move(metadata)};
  mcap::Fields f;
  f.u16(c.id).u16(c.schema_id).string(c.topic).string(c.message_encoding).string_map(c.metadata);
  chunk_ += mcap::record(mcap::kChannel, f.str());
  channel_counts_[c.id] = 0;
  channels_.push_back(std::move(c));
  return channels_.back().id;
}

void McapWriter::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                       std::uint64_t publish_time_ns, std::string_view data) {
  if (closed_) throw std::logic_error("McapWriter: write after close");
  if (channel_id >= channels_.size()) throw std::invalid_argument("McapWriter: unknown channel " + std::to_string(channel_id));
  // A message that would stretch the chunk past its duration starts the next one.
  if (chunk_has_messages_ && log_time_ns >= chunk_start_ns_ &&
      log_time_ns - chunk_start_ns_ >= options_.chunk_duration_ns)
    write_chunk();
  mcap::Fields f;
  f.u16(channel_id).u32(sequence).u64(log_time_ns).u64(publish_time_ns).bytes(data);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += mcap::record(mcap::kMessage, f.str());
  if (!chunk_has_messages_) {
    chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (stats_.messages == 0) stats_.message_start_ns = stats_.message_end_ns = log_time_ns;
  stats_.message_start_ns = std::min(stats_.message_start_ns, log_time_ns);
  stats_.message_end_ns = std::max(stats_.message_end_ns, log_time_ns);
  ++stats_.messages;
  stats_.payload_bytes += data.size();
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_bytes) write_chunk();
}

void McapWriter::write_chunk() {
  if (chunk_.empty()) return;
  std::string compressed;
  if (options_.compression == Compression::kZstd) {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), 3);
    if (ZSTD_isError(n) != 0) throw InputError(path_.string(), std::string("zstd: ") + ZSTD_getErrorName(n));
    compressed.resize(n);
  }
  const std::string& records = options_.compression == Compression::kZstd ? compressed : chunk_;
  mcap::Fields f;
  f.u64(chunk_has_messages_ ? chunk_start_ns_ : 0)
      .u64(chunk_has_messages_ ? chunk_end_ns_ : 0)
      .u64(chunk_.size())
      .u32(mcap::crc32_of(0, chunk_))
      .string(to_string(options_.compression))
      .u64(records.size())
      .bytes(records);
  ChunkIndex index{};
  index.start_ns = chunk_has_messages_ ? chunk_start_ns_ : 0;
  index.end_ns = chunk_has_messages_ ? chunk_end_ns_ : 0;
  index.offset = stats_.bytes_written;
  const std::string chunk_record = mcap::record(mcap::kChunk, f.str());
  index.length = chunk_record.size();
  index.compressed = records.size();
  index.uncompressed = chunk_.size();
  std::string indexes;
  for (const auto& [channel, entries] : chunk_index_) {
    mcap::Fields array;
    for (const auto& [time, offset] : entries) array.u64(time).u64(offset);
    mcap::Fields m;
    m.u16(channel).string(array.str());
    index.index_offsets[channel] = index.offset + index.length + indexes.size();
    indexes += mcap::record(mcap::kMessageIndex, m.str());
  }
  index.index_length = indexes.size();
  write_bytes(chunk_record);
  write_bytes(indexes);
  chunk_indexes_.push_back(std::move(index));
  ++stats_.chunks;
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
  flush();
}

void McapWriter::add_metadata(std::string name, const std::map<std::string, std::string>& metadata) {
  write_chunk();  // keeps records in time order: what was received before comes first
  mcap::Fields f;
  f.string(name).string_map(metadata);
  const std::string r = mcap::record(mcap::kMetadata, f.str());
  metadata_indexes_.push_back({stats_.bytes_written, r.size(), std::move(name)});
  write_bytes(r);
}

void McapWriter::flush() {
  if (closed_) return;
  if (std::fflush(file_) != 0) throw InputError(path_.string(), std::string("write failed: ") + std::strerror(errno));
}

void McapWriter::close() {
  if (closed_) return;
  write_chunk();
  mcap::Fields data_end;
  data_end.u32(data_crc_);
  write_bytes(mcap::record(mcap::kDataEnd, data_end.str()));

  // Summary: each group of one opcode, remembered for its Summary Offset record.
  summary_start_ = stats_.bytes_written;
  std::vector<std::pair<mcap::Opcode, std::pair<std::uint64_t, std::uint64_t>>> groups;
  auto group = [&](mcap::Opcode op, const std::vector<std::string>& contents) {
    if (contents.empty()) return;
    const std::uint64_t start = stats_.bytes_written;
    for (const std::string& c : contents) write_bytes(mcap::record(op, c));
    groups.push_back({op, {start, stats_.bytes_written - start}});
  };
  std::vector<std::string> records;
  for (const McapSchema& s : schemas_) {
    mcap::Fields f;
    f.u16(s.id).string(s.name).string(s.encoding).string(s.data);
    records.push_back(f.str());
  }
  group(mcap::kSchema, records);
  records.clear();
  for (const McapChannel& c : channels_) {
    mcap::Fields f;
    f.u16(c.id).u16(c.schema_id).string(c.topic).string(c.message_encoding).string_map(c.metadata);
    records.push_back(f.str());
  }
  group(mcap::kChannel, records);
  {
    mcap::Fields counts;
    for (const auto& [channel, n] : channel_counts_) counts.u16(channel).u64(n);
    mcap::Fields f;
    f.u64(stats_.messages)
        .u16(static_cast<std::uint16_t>(schemas_.size()))
        .u32(static_cast<std::uint32_t>(channels_.size()))
        .u32(0)
        .u32(static_cast<std::uint32_t>(metadata_indexes_.size()))
        .u32(static_cast<std::uint32_t>(stats_.chunks))
        .u64(stats_.message_start_ns)
        .u64(stats_.message_end_ns)
        .string(counts.str());
    group(mcap::kStatistics, {f.str()});
  }
  records.clear();
  for (const ChunkIndex& c : chunk_indexes_) {
    mcap::Fields offsets;
    for (const auto& [channel, offset] : c.index_offsets) offsets.u16(channel).u64(offset);
    mcap::Fields f;
    f.u64(c.start_ns)
        .u64(c.end_ns)
        .u64(c.offset)
        .u64(c.length)
        .string(offsets.str())
        .u64(c.index_length)
        .string(to_string(options_.compression))
        .u64(c.compressed)
        .u64(c.uncompressed);
    records.push_back(f.str());
  }
  group(mcap::kChunkIndex, records);
  records.clear();
  for (const MetadataIndex& m : metadata_indexes_) {
    mcap::Fields f;
    f.u64(m.offset).u64(m.length).string(m.name);
    records.push_back(f.str());
  }
  group(mcap::kMetadataIndex, records);

  const std::uint64_t summary_offset_start = stats_.bytes_written;
  for (const auto& [op, span] : groups) {
    mcap::Fields f;
    f.u8(op).u64(span.first).u64(span.second);
    write_bytes(mcap::record(mcap::kSummaryOffset, f.str()));
  }
  // The footer's CRC covers the summary up to and including its own summary_offset_start.
  mcap::Fields footer_start;
  footer_start.u8(mcap::kFooter).u64(8 + 8 + 4).u64(summary_start_).u64(summary_offset_start);
  write_bytes(footer_start.str());
  mcap::Fields footer_end;
  footer_end.u32(summary_crc_);
  write_bytes(footer_end.str());
  write_bytes(std::string_view(mcap::kMagic, sizeof mcap::kMagic));
  closed_ = true;
  const bool flushed = std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!flushed || !closed) throw InputError(path_.string(), std::string("write failed: ") + std::strerror(errno));
}

}  // namespace stylecast::bag
