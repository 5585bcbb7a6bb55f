#pragma once
// The byte level of MCAP (mcap.dev/spec, "Serialization"): little-endian integers, uint32
// length-prefixed strings and maps, and the record opcodes. Private to lib/src/bag.
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>

namespace stylecast::bag::mcap {

inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Opcode (1 byte) and content length (uint64).
inline constexpr std::size_t kRecordPrefixBytes = 9;

/// MCAP's CRC-32 (zlib's: the IEEE polynomial), continued from `crc` over `bytes`.
inline std::uint32_t crc32_of(std::uint32_t crc, std::string_view bytes) {
  // zlib takes uInt lengths: large buffers go in pieces.
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), std::size_t{1} << 30);
    crc = static_cast<std::uint32_t>(::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n)));
    bytes.remove_prefix(n);
  }
  return crc;
}

/// Appends the serialized fields of a record.
class Fields {
 public:
  Fields& u8(std::uint8_t v) { return raw(&v, 1); }
  Fields& u16(std::uint16_t v) { return little(v, 2); }
  Fields& u32(std::uint32_t v) { return little(v, 4); }
  Fields& u64(std::uint64_t v) { return little(v, 8); }
  Fields& string(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size()));
    return raw(s.data(), s.size());
  }
  Fields& bytes(std::string_view s) { return raw(s.data(), s.size()); }
  Fields& string_map(const std::map<std::string, std::string>& m) {
    Fields body;
    for (const auto& [k, v] : m) body.string(k).string(v);
    return string(body.str());
  }
  const std::string& str() const { return out_; }

 private:
  Fields& little(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
    return *this;
  }
  Fields& raw(const void* p, std::size_t n) {
    out_.append(static_cast<const char*>(p), n);
    return *this;
  }
  std::string out_;
};

/// <opcode><length><content>.
inline std::string record(Opcode op, std::string_view content) {
  Fields f;
  f.u8(op).u64(content.size()).bytes(content);
  return f.str();
}

/// Reads the fields of a record's content; every read checks the bounds (false: too short).
class Cursor {
 public:
  explicit Cursor(std::string_view data) : data_(data) {}
  bool u8(std::uint8_t& v) { return little(v, 1); }
  bool u16(std::uint16_t& v) { return little(v, 2); }
  bool u32(std::uint32_t& v) { return little(v, 4); }
  bool u64(std::uint64_t& v) { return little(v, 8); }
  bool string(std::string& s) {
    std::uint32_t n = 0;
    if (!u32(n) || n > left()) return false;
    s.assign(data_.substr(at_, n));
    at_ += n;
    return true;
  }
  bool string_map(std::map<std::string, std::string>& m) {
    std::string body;
    if (!string(body)) return false;
    Cursor c(body);
    while (c.left() > 0) {
      std::string k, v;
      if (!c.string(k) || !c.string(v)) return false;
      m[k] = v;
    }
    return true;
  }
  std::string_view rest() {
    std::string_view r = data_.substr(at_);
    at_ = data_.size();
    return r;
  }
  std::size_t left() const { return data_.size() - at_; }

 private:
  template <typename T>
  bool little(T& v, int n) {
    if (left() < static_cast<std::size_t>(n)) return false;
    std::uint64_t x = 0;
    for (int i = 0; i < n; ++i) x |= std::uint64_t{static_cast<unsigned char>(data_[at_ + i])} << (8 * i);
    v = static_cast<T>(x);
    at_ += n;
    return true;
  }
  std::string_view data_;
  std::size_t at_ = 0;
};

}  // namespace stylecast::bag::mcap
