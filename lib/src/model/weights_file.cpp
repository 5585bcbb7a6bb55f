// weights.bin (parameters.hpp): the trained parameters in a format of our own, read without
// libtorch. Everything in the file is checked before a value is used: a model file crosses
// machines and a robot computer must refuse a bad copy with a message, never crash on it.
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/parameters.hpp"

namespace stylecast::model {
namespace {

constexpr char kMagic[8] = {'S', 'C', 'W', 'E', 'I', 'G', 'H', 'T'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kAlign = 64;
// A bound on what a table entry may claim before it is compared with anything, so that a
// corrupt length cannot make the reader allocate or loop on its say-so.
constexpr std::uint32_t kMaxNameBytes = 256;

std::size_t aligned(std::size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

// Little-endian encoding, independent of the host's byte order.
template <typename T>
void put(std::string& out, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((static_cast<std::uint64_t>(value) >> (8 * i)) & 0xff));
}
void put_float(std::string& out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  put(out, u);
}

std::string shape_text(long rows, long cols, int rank) {
  return rank == 1 ? "[" + std::to_string(rows) + "]" : "[" + std::to_string(rows) + ", " + std::to_string(cols) + "]";
}

/// Reads the file's bytes in order; any read past the end is an InputError naming the file.
class Cursor {
 public:
  Cursor(const std::string& bytes, std::size_t end, const std::string& path) : bytes_(bytes), end_(end), path_(path) {}
  template <typename T>
  T get(const char* what) {
    need(sizeof(T), what);
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[at_ + i])) << (8 * i);
    at_ += sizeof(T);
    return static_cast<T>(v);
  }
  std::string text(std::size_t n, const char* what) {
    need(n, what);
    std::string s = bytes_.substr(at_, n);
    at_ += n;
    return s;
  }
  std::size_t at() const { return at_; }

 private:
  void need(std::size_t n, const char* what) const {
    if (n > end_ - at_) throw InputError(path_, std::string("truncated weights table (") + what + ")");
  }
  const std::string& bytes_;
  std::size_t end_, at_ = 0;
  const std::string& path_;
};

}  // namespace

void write_weights_file(const std::filesystem::path& path, const ParameterMap& parameters,
                        const std::vector<ParameterShape>& shapes) {
  std::string table;
  std::size_t data_bytes = 0;
  std::vector<std::size_t> offsets;
  for (const auto& s : shapes) {
    auto it = parameters.find(s.name);
    if (it == parameters.end() || it->second.rows() != s.rows || it->second.cols() != s.cols)
      throw std::invalid_argument("write_weights_file: parameter " + s.name + " is missing or not " +
                                  shape_text(s.rows, s.cols, s.rank));
    put<std::uint32_t>(table, static_cast<std::uint32_t>(s.name.size()));
    table += s.name;
    put<std::uint32_t>(table, static_cast<std::uint32_t>(s.rank));
    put<std::uint64_t>(table, static_cast<std::uint64_t>(s.rows));
    if (s.rank == 2) put<std::uint64_t>(table, static_cast<std::uint64_t>(s.cols));
    put<std::uint64_t>(table, data_bytes);
    offsets.push_back(data_bytes);
    data_bytes = aligned(data_bytes + sizeof(float) * static_cast<std::size_t>(s.rows * s.cols));
  }
  std::string out(kMagic, sizeof kMagic);
  put<std::uint32_t>(out, kVersion);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(shapes.size()));
  put<std::uint64_t>(out, table.size());
  out += table;
  out.resize(aligned(out.size()), '\0');
  const std::size_t data_start = out.size();
  out.resize(data_start + data_bytes, '\0');
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    const Eigen::MatrixXf& m = parameters.at(shapes[k].name);
    std::string values;
    values.reserve(sizeof(float) * m.size());
    for (Eigen::Index r = 0; r < m.rows(); ++r)  // row-major, as torch stores it
      for (Eigen::Index c = 0; c < m.cols(); ++c) put_float(values, m(r, c));
    out.replace(data_start + offsets[k], values.size(), values);
  }
  const auto crc = crc32(0L, reinterpret_cast<const Bytef*>(out.data()), static_cast<uInt>(out.size()));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(crc));
  out.append(kMagic, sizeof kMagic);
  write_file_atomically(path, out);
}

ParameterMap read_weights_file(const std::filesystem::path& path_in, const std::vector<ParameterShape>& expected) {
  const std::string path = path_in.string();
  std::ifstream is(path_in, std::ios::binary);
  if (!is) throw InputError(path, "cannot open the weights file");
  const std::string bytes((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  if (is.bad()) throw InputError(path, "cannot read the weights file");
  constexpr std::size_t kHeader = sizeof kMagic + 4 + 4 + 8, kFooter = 4 + sizeof kMagic;
  if (bytes.size() < kHeader + kFooter || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw InputError(path, "not a stylecast weights file (no SCWEIGHT header)");
  if (std::memcmp(bytes.data() + bytes.size() - sizeof kMagic, kMagic, sizeof kMagic) != 0)
    throw InputError(path, "truncated weights file (no SCWEIGHT trailer; " + std::to_string(bytes.size()) + " bytes)");
  const std::size_t body = bytes.size() - kFooter;
  std::uint32_t stored = 0;
  for (int i = 0; i < 4; ++i) stored |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[body + i])) << (8 * i);
  const auto crc = static_cast<std::uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(body)));
  if (crc != stored) throw InputError(path, "corrupt weights file (CRC-32 mismatch)");

  Cursor c(bytes, body, path);
  c.text(sizeof kMagic, "magic");
  const auto version = c.get<std::uint32_t>("version");
  if (version != kVersion)
    throw InputError(path, "weights file version " + std::to_string(version) + ", this build reads version " +
                               std::to_string(kVersion));
  const auto count = c.get<std::uint32_t>("count");
  const auto table_bytes = c.get<std::uint64_t>("table size");
  if (table_bytes > body - c.at()) throw InputError(path, "weights table runs past the end of the file");
  const std::size_t data_start = aligned(c.at() + table_bytes);
  if (data_start > body) throw InputError(path, "weights table runs past the end of the file");
  const std::size_t data_bytes = body - data_start;

  ParameterMap out;
  Cursor t(bytes, c.at() + table_bytes, path);
  t.text(c.at(), "header");
  for (std::uint32_t k = 0; k < count; ++k) {
    const auto name_bytes = t.get<std::uint32_t>("name length");
    if (name_bytes == 0 || name_bytes > kMaxNameBytes) throw InputError(path, "weights table: a name of " + std::to_string(name_bytes) + " bytes");
    const std::string name = t.text(name_bytes, "name");
    const auto rank = t.get<std::uint32_t>("rank");
    if (rank != 1 && rank != 2) throw InputError(path, "parameter " + name + " has rank " + std::to_string(rank) + " (1 or 2)");
    const auto rows = t.get<std::uint64_t>("size");
    const std::uint64_t cols = rank == 2 ? t.get<std::uint64_t>("size") : 1;
    const auto offset = t.get<std::uint64_t>("offset");
    if (out.count(name)) throw InputError(path, "parameter " + name + " appears twice");
    // Compared with what model.json implies before its size is trusted.
    auto want = std::find_if(expected.begin(), expected.end(), [&](const ParameterShape& s) { return s.name == name; });
    if (want == expected.end()) throw InputError(path, "unexpected parameter " + name + " (not in model.json's network)");
    if (static_cast<long>(rank) != want->rank || rows != static_cast<std::uint64_t>(want->rows) ||
        cols != static_cast<std::uint64_t>(want->cols))
      throw InputError(path, "parameter " + name + " has shape " + shape_text(static_cast<long>(rows), static_cast<long>(cols), static_cast<int>(rank)) +
                                 ", model.json implies " + shape_text(want->rows, want->cols, want->rank));
    const std::uint64_t size = sizeof(float) * rows * cols;
    if (offset % kAlign != 0 || offset > data_bytes || size > data_bytes - offset)
      throw InputError(path, "parameter " + name + "'s data lies outside the file");
    Eigen::MatrixXf m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    const char* p = bytes.data() + data_start + offset;
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      for (Eigen::Index col = 0; col < m.cols(); ++col, p += 4) {
        std::uint32_t u = 0;
        for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(static_cast<unsigned char>(p[i])) << (8 * i);
        float f;
        std::memcpy(&f, &u, sizeof f);
        m(r, col) = f;
      }
    if (!m.allFinite()) throw InputError(path, "parameter " + name + " is not finite");
    out.emplace(name, std::move(m));
  }
  for (const auto& s : expected)
    if (!out.count(s.name)) throw InputError(path, "missing parameter " + s.name);
  return out;
}

}  // namespace stylecast::model
