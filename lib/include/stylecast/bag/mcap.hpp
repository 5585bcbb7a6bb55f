#pragma once
// MCAP (mcap.dev/spec), the container format of rosbag2 and Foxglove: a writer and a
// sequential reader of the records stylecast needs. No MCAP library is packaged in Debian and
// the format is small, so it is written here, once; bag.hpp puts stylecast topics in it.
//
// What the writer produces: magic, Header, then Chunks (zstd or uncompressed) holding the
// Schema, Channel and Message records, each chunk followed by its Message Index records; on
// close() a Data End with the data section's CRC-32, a summary (Schemas, Channels,
// Statistics, Chunk Indexes, Metadata Indexes) grouped by opcode with Summary Offset records,
// the Footer with the summary's CRC-32, and the closing magic. Every chunk is flushed to the
// file as it is written, so a recorder killed at any moment loses at most the chunk it was
// filling (McapWriterOptions says when a chunk is full).
//
// What the reader accepts: any MCAP file whose chunks are uncompressed or zstd. It reads the
// data section front to back and stops at the first record it cannot take (cut short, bad CRC,
// a length beyond the file), saying where and why in damage(); everything before it is
// delivered. A file without Footer and magic at its end was not closed (closed() is false).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace stylecast::bag {

enum class Compression { kNone, kZstd };

/// "" or "zstd", as the Chunk record names it.
std::string_view to_string(Compression compression);

struct McapWriterOptions {
  Compression compression = Compression::kZstd;
  /// A chunk is written once its uncompressed records reach this size ...
  std::size_t chunk_bytes = std::size_t{1} << 20;
  /// ... or once it spans this much log time, whichever comes first: what a SIGKILL can lose.
  std::uint64_t chunk_duration_ns = 1'000'000'000;
  std::string profile;  ///< Header.profile ("" : none of the well-known ones)
  std::string library = "stylecast 0.1.0";
};

struct McapSchema {
  std::uint16_t id = 0;
  std::string name;      ///< e.g. "stylecast.msgs.PoseFrame"
  std::string encoding;  ///< e.g. "protobuf"
  std::string data;      ///< e.g. a binary FileDescriptorSet
};

struct McapChannel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
  std::map<std::string, std::string> metadata;
};

struct McapMessage {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::string data;
};

/// Counts the writer keeps (and writes as the Statistics record).
struct McapWriteStatistics {
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::uint64_t message_start_ns = 0, message_end_ns = 0;  ///< 0 when there are no messages
  std::uint64_t bytes_written = 0;                         ///< file size so far
  std::uint64_t payload_bytes = 0;                         ///< sum of message data sizes
};

class McapWriter {
 public:
  /// Creates (truncates) `path` and writes magic and Header. Throws InputError naming the path.
  McapWriter(const std::filesystem::path& path, McapWriterOptions options = {});
  /// Closes the file if close() was not called (errors are swallowed: call close()).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// A new schema; ids count from 1. Written into the current chunk, before any channel using it.
  std::uint16_t add_schema(std::string name, std::string encoding, std::string data);
  /// A new channel on a schema returned by add_schema (std::invalid_argument otherwise).
  std::uint16_t add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                            std::map<std::string, std::string> metadata = {});
  /// One message on a channel returned by add_channel. Writes the chunk when it is full.
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
             std::uint64_t publish_time_ns, std::string_view data);
  /// A Metadata record (outside chunks), indexed in the summary.
  void add_metadata(std::string name, const std::map<std::string, std::string>& metadata);
  /// Writes the open chunk now (nothing when it is empty) and flushes the file.
  void flush();
  /// Writes the last chunk, Data End, summary, Footer and magic. Throws InputError on an I/O
  /// error. Idempotent.
  void close();

  const McapWriteStatistics& statistics() const { return stats_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length, index_length, compressed, uncompressed;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  struct MetadataIndex {
    std::uint64_t offset, length;
    std::string name;
  };
  void write_bytes(std::string_view bytes);
  void write_chunk();

  std::filesystem::path path_;
  McapWriterOptions options_;
  std::FILE* file_ = nullptr;
  std::uint32_t data_crc_ = 0;     // of every byte written before Data End
  std::uint64_t summary_start_ = 0;  // 0 while writing the data section
  std::uint32_t summary_crc_ = 0;    // of the summary written so far
  bool closed_ = false;
  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  // The open chunk: its records, its time span and each channel's (log time, offset) index.
  std::string chunk_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;
  McapWriteStatistics stats_;
};

/// Largest record (and uncompressed chunk) the reader accepts: a damaged length field must not
/// make it allocate gigabytes.
inline constexpr std::uint64_t kMaxMcapRecordBytes = std::uint64_t{256} << 20;

class McapReader {
 public:
  /// Opens `path` and checks the magic and the Header. Throws InputError naming the path (not
  /// an MCAP file, an unreadable file).
  explicit McapReader(const std::filesystem::path& path);

  /// The next Message record in file order; nullopt at the end of the data section or at
  /// damage (see damage()). Schemas and channels are known from where their records were read.
  std::optional<McapMessage> next();

  const std::map<std::uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, McapChannel>& channels() const { return channels_; }
  /// nullptr when the channel (or its schema) has not been seen.
  const McapChannel* channel(std::uint16_t id) const;
  const McapSchema* schema_of(const McapChannel& channel) const;

  /// After next() returned nullopt: true when the file ends in Footer and magic.
  bool closed() const { return closed_; }
  /// After next() returned nullopt: why reading stopped early, e.g. "byte 40213: Chunk record
  /// of 1048700 bytes, the file ends after 2211" (empty when the data section was read whole).
  const std::string& damage() const { return damage_; }
  std::uint64_t chunks() const { return chunks_; }
  const std::string& profile() const { return profile_; }
  const std::string& library() const { return library_; }
  std::uint64_t file_bytes() const { return file_bytes_; }
  const std::filesystem::path& path() const { return path_; }
  /// Metadata records read so far, by name.
  const std::map<std::string, std::map<std::string, std::string>>& metadata() const { return metadata_; }

 private:
  bool read_top_record();   // false at the end (damage_ set when early)
  bool take_chunk(const std::string& content, std::uint64_t at);
  bool take_inner(std::uint8_t op, std::string_view content, std::uint64_t at);
  void stop(std::uint64_t at, const std::string& why);

  std::filesystem::path path_;
  std::ifstream in_;
  std::uint64_t file_bytes_ = 0;
  std::uint64_t position_ = 0;
  std::string profile_, library_;
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::map<std::string, std::map<std::string, std::string>> metadata_;
  std::vector<McapMessage> pending_;  // messages of the chunk being delivered
  std::size_t pending_next_ = 0;
  std::uint64_t chunks_ = 0;
  bool ended_ = false;
  bool in_summary_ = false;
  bool closed_ = false;
  std::uint32_t data_crc_ = 0;  // running CRC-32 of the data section read so far
  std::string damage_;
};

}  // namespace stylecast::bag
