// The ZIP structure checked here is PKWARE's APPNOTE (what torch::save writes through miniz):
// end of central directory (with the ZIP64 locator and record libtorch always writes), the
// central directory's file headers (ZIP64 extra field for sizes and offsets past 4 GB), and
// each entry's local header, then its data: stored, or deflated (libtorch deflates the
// archive's code/ entry).
#include "weights_archive.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>

#include "stylecast/common/error.hpp"

namespace stylecast::model {
namespace {

constexpr std::uint32_t kEndOfCentralDirectory = 0x06054b50;
constexpr std::uint32_t kZip64Locator = 0x07064b50;
constexpr std::uint32_t kZip64EndOfCentralDirectory = 0x06064b50;
constexpr std::uint32_t kCentralFileHeader = 0x02014b50;
constexpr std::uint32_t kLocalFileHeader = 0x04034b50;
constexpr std::uint32_t kInZip64Field = 0xffffffffu;

class Reader {
 public:
  Reader(const std::filesystem::path& path, const std::string& bytes) : path_(path), bytes_(bytes) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path_.string(), "corrupt weights (not the archive torch::save wrote): " + what);
  }
  std::uint64_t size() const { return bytes_.size(); }
  void need(std::uint64_t at, std::uint64_t n, const char* what) const {
    if (at > size() || n > size() - at) fail(std::string(what) + " runs past the end of the file");
  }
  std::uint64_t le(std::uint64_t at, int n, const char* what) const {
    need(at, static_cast<std::uint64_t>(n), what);
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes_[at + i]);
    return v;
  }
  std::uint32_t u16(std::uint64_t at, const char* what) const { return static_cast<std::uint32_t>(le(at, 2, what)); }
  std::uint32_t u32(std::uint64_t at, const char* what) const { return static_cast<std::uint32_t>(le(at, 4, what)); }
  std::uint64_t u64(std::uint64_t at, const char* what) const { return le(at, 8, what); }
  const unsigned char* data(std::uint64_t at) const { return reinterpret_cast<const unsigned char*>(bytes_.data()) + at; }

 private:
  const std::filesystem::path& path_;
  const std::string& bytes_;
};

struct Directory {
  std::uint64_t entries = 0, offset = 0, size = 0, end = 0;  // end: where the directory must stop
};

Directory find_directory(const Reader& r) {
  if (r.size() < 22) r.fail("too short for a ZIP archive");
  // The end record is the last 22 bytes plus a comment of up to 64 KB.
  std::uint64_t eocd = r.size() - 22;
  const std::uint64_t lowest = r.size() > 22 + 65535 ? r.size() - 22 - 65535 : 0;
  while (!(r.u32(eocd, "end record") == kEndOfCentralDirectory && eocd + 22 + r.u16(eocd + 20, "comment") == r.size())) {
    if (eocd == lowest) r.fail("no end of central directory record");
    --eocd;
  }
  Directory d;
  d.entries = r.u16(eocd + 10, "end record");
  d.size = r.u32(eocd + 12, "end record");
  d.offset = r.u32(eocd + 16, "end record");
  d.end = eocd;
  if (eocd >= 20 && r.u32(eocd - 20, "ZIP64 locator") == kZip64Locator) {
    const std::uint64_t z = r.u64(eocd - 20 + 8, "ZIP64 locator");
    if (z > eocd - 20 || r.u32(z, "ZIP64 end record") != kZip64EndOfCentralDirectory)
      r.fail("the ZIP64 locator does not point at a ZIP64 end record");
    d.entries = r.u64(z + 32, "ZIP64 end record");
    d.size = r.u64(z + 40, "ZIP64 end record");
    d.offset = r.u64(z + 48, "ZIP64 end record");
    d.end = z;
  }
  if (d.offset > d.end || d.size > d.end - d.offset) r.fail("the central directory lies outside the file");
  if (d.entries == 0) r.fail("the archive has no entries");
  if (d.entries > d.size / 46) r.fail("more entries than the central directory can hold");
  return d;
}

/// CRC-32 of an entry's content, inflating it when deflated; its uncompressed size must be
/// exactly `expected_size` (never more is produced: the output is not kept).
std::uint32_t content_crc(const Reader& r, const std::string& name, int method, std::uint64_t at,
                          std::uint64_t compressed, std::uint64_t expected_size) {
  if (method == 0) {
    if (compressed != expected_size) r.fail(name + ": stored with two different sizes");
    return static_cast<std::uint32_t>(crc32_z(crc32_z(0, Z_NULL, 0), r.data(at), compressed));
  }
  if (method != 8) r.fail(name + ": compression method " + std::to_string(method) + " (only stored and deflated)");
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) r.fail(name + ": cannot start inflating");
  std::array<unsigned char, 1 << 16> out{};
  std::uint64_t produced = 0, consumed = 0;
  uLong crc = crc32_z(0, Z_NULL, 0);
  int status = Z_OK;
  while (status != Z_STREAM_END) {
    const std::uint64_t chunk = std::min<std::uint64_t>(compressed - consumed, 1u << 30);
    z.next_in = const_cast<unsigned char*>(r.data(at + consumed));
    z.avail_in = static_cast<uInt>(chunk);
    z.next_out = out.data();
    z.avail_out = static_cast<uInt>(out.size());
    status = inflate(&z, Z_NO_FLUSH);
    consumed += chunk - z.avail_in;
    const std::uint64_t n = out.size() - z.avail_out;
    produced += n;
    crc = crc32_z(crc, out.data(), n);
    // Z_BUF_ERROR: no progress possible, i.e. the data ended before the deflate stream did.
    if ((status != Z_OK && status != Z_STREAM_END) || produced > expected_size) {
      inflateEnd(&z);
      r.fail(name + ": its deflated data is corrupt");
    }
  }
  inflateEnd(&z);
  if (produced != expected_size) r.fail(name + ": inflates to a different size than the directory says");
  return static_cast<std::uint32_t>(crc);
}

}  // namespace

void check_weights_archive(const std::filesystem::path& path) {
  std::ifstream is(path, std::ios::binary);
  if (!is) throw InputError(path.string(), "cannot open the weights file");
  const std::string bytes((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  const Reader r(path, bytes);
  const Directory d = find_directory(r);
  std::uint64_t p = d.offset;
  for (std::uint64_t i = 0; i < d.entries; ++i) {
    if (r.u32(p, "central directory") != kCentralFileHeader) r.fail("a central directory entry has no signature");
    const std::uint32_t flags = r.u16(p + 8, "central directory"), method = r.u16(p + 10, "central directory");
    const std::uint32_t crc = r.u32(p + 16, "central directory");
    std::uint64_t compressed = r.u32(p + 20, "central directory"), uncompressed = r.u32(p + 24, "central directory");
    const std::uint32_t name_length = r.u16(p + 28, "central directory"), extra_length = r.u16(p + 30, "central directory");
    const std::uint32_t comment_length = r.u16(p + 32, "central directory");
    std::uint64_t local = r.u32(p + 42, "central directory");
    r.need(p + 46, std::uint64_t{name_length} + extra_length + comment_length, "a central directory entry");
    const std::string name(reinterpret_cast<const char*>(r.data(p + 46)), name_length);
    if (flags & 1u) r.fail(name + ": encrypted");
    // Sizes and offset that do not fit 32 bits are in the ZIP64 extra field, in this order.
    if (uncompressed == kInZip64Field || compressed == kInZip64Field || local == kInZip64Field) {
      std::uint64_t e = p + 46 + name_length, extra_end = e + extra_length;
      bool found = false;
      while (!found && e + 4 <= extra_end) {
        const std::uint32_t id = r.u16(e, "extra field"), length = r.u16(e + 2, "extra field");
        if (e + 4 + length > extra_end) r.fail(name + ": an extra field runs past its entry");
        if (id == 1) {
          std::uint64_t q = e + 4;
          auto take = [&](std::uint64_t& field) {
            if (field != kInZip64Field) return;
            if (q + 8 > e + 4 + length) r.fail(name + ": the ZIP64 field is too short");
            field = r.u64(q, "ZIP64 field");
            q += 8;
          };
          take(uncompressed);
          take(compressed);
          take(local);
          found = true;
        }
        e += 4 + length;
      }
      if (!found) r.fail(name + ": sizes marked as ZIP64 without a ZIP64 field");
    }
    if (r.u32(local, "a local header") != kLocalFileHeader) r.fail(name + ": its local header has no signature");
    const std::uint64_t at =
        local + 30 + r.u16(local + 26, "a local header") + std::uint64_t{r.u16(local + 28, "a local header")};
    if (at > d.offset || compressed > d.offset - at) r.fail(name + ": its data runs into the central directory");
    if (content_crc(r, name, static_cast<int>(method), at, compressed, uncompressed) != crc)
      r.fail(name + ": CRC-32 mismatch (the content was changed or damaged)");
    p += 46 + std::uint64_t{name_length} + extra_length + comment_length;
    if (p > d.offset + d.size) r.fail("the central directory's entries run past its size");
  }
}

}  // namespace stylecast::model
