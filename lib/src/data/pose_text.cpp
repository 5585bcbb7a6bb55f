#include "stylecast/data/pose_text.hpp"

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "stylecast/common/error.hpp"

namespace stylecast::data {
namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
  return s;
}

// Shown in messages; long garbage is cut so one bad line cannot flood a terminal.
std::string quoted(std::string_view s) {
  constexpr std::size_t kMax = 32;
  std::string out = "'";
  out.append(s.substr(0, kMax));
  if (s.size() > kMax) out += "...";
  return out + "'";
}

double parse_value(std::string_view field, const std::string& source, std::size_t line, std::size_t column) {
  std::string_view number = field;
  // from_chars rejects a leading '+', which other writers emit.
  if (number.size() > 1 && number.front() == '+' && number[1] != '-' && number[1] != '+') number.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  const std::string where = " in column " + std::to_string(column);
  if (ec == std::errc::result_out_of_range)
    throw InputError(source, line, "value " + quoted(field) + " out of range" + where);
  if (ec != std::errc() || end != number.data() + number.size())
    throw InputError(source, line, "bad number " + quoted(field) + where);
  if (!std::isfinite(value)) throw InputError(source, line, "non-finite value " + quoted(field) + where);
  return value;
}

// Appends the values of one line (without its '\n') and returns how many there were.
std::size_t parse_line(std::string_view text, const std::string& source, std::size_t line,
                       std::vector<double>& values) {
  std::string_view rest = trim(text);
  // One trailing comma is tolerated: some writers end every value with one.
  if (!rest.empty() && rest.back() == ',') rest = trim(rest.substr(0, rest.size() - 1));
  std::size_t count = 0;
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view field = trim(rest.substr(0, comma));
    ++count;
    if (field.empty()) throw InputError(source, line, "empty value in column " + std::to_string(count));
    values.push_back(parse_value(field, source, line, count));
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return count;
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

}  // namespace

kinematics::PoseSequence parse_pose_text(std::string_view text, const std::string& source,
                                         std::size_t expected_values) {
  std::vector<double> values;
  std::size_t columns = expected_values;
  std::size_t frames = 0;
  std::size_t line = 0;
  std::size_t first_blank_line = 0;  // a blank line is fine only if no frame follows it
  std::size_t pos = 0;
  while (pos < text.size()) {
    ++line;
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view content = text.substr(pos, eol - pos);
    pos = eol + 1;
    if (trim(content).empty()) {
      if (first_blank_line == 0) first_blank_line = line;
      continue;
    }
    if (first_blank_line != 0) throw InputError(source, first_blank_line, "blank line between frames");
    if (columns == 0 && frames == 0) {
      // Size the buffer once from the first line so large files parse without regrowth.
      columns = parse_line(content, source, line, values);
      values.reserve(columns * (text.size() / (content.size() + 1) + 1));
    } else {
      const std::size_t got = parse_line(content, source, line, values);
      if (got != columns)
        throw InputError(source, line,
                         "expected " + std::to_string(columns) + " values, got " + std::to_string(got));
    }
    ++frames;
  }
  if (frames == 0) throw InputError(source, "empty file: no frames");
  kinematics::PoseSequence poses(static_cast<Eigen::Index>(frames), static_cast<Eigen::Index>(columns));
  std::memcpy(poses.data(), values.data(), values.size() * sizeof(double));  // both row-major
  return poses;
}

std::string read_file_bytes(const std::filesystem::path& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) throw InputError(path.string(), std::string("cannot open: ") + std::strerror(errno));
  std::string bytes;
  std::array<char, 1 << 16> buffer;
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), file.get())) > 0) bytes.append(buffer.data(), n);
  if (std::ferror(file.get())) throw InputError(path.string(), std::string("read failed: ") + std::strerror(errno));
  return bytes;
}

kinematics::PoseSequence read_pose_text(const std::filesystem::path& path, std::size_t expected_values) {
  return parse_pose_text(read_file_bytes(path), path.string(), expected_values);
}

std::string format_pose_text(const kinematics::PoseSequence& poses) {
  std::string out;
  // ~10 characters a value for typical data; to_chars needs at most 24 for a double.
  out.reserve(static_cast<std::size_t>(poses.size()) * 12);
  std::array<char, 32> buffer;
  for (Eigen::Index f = 0; f < poses.rows(); ++f) {
    for (Eigen::Index c = 0; c < poses.cols(); ++c) {
      if (c > 0) out += ',';
      const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), poses(f, c));
      out.append(buffer.data(), result.ptr);
    }
    out += '\n';
  }
  return out;
}

void write_pose_text(const std::filesystem::path& path, const kinematics::PoseSequence& poses) {
  const std::string text = format_pose_text(poses);
  File file(std::fopen(path.c_str(), "wb"));
  if (!file) throw InputError(path.string(), std::string("cannot open for writing: ") + std::strerror(errno));
  if (std::fwrite(text.data(), 1, text.size(), file.get()) != text.size())
    throw InputError(path.string(), std::string("write failed: ") + std::strerror(errno));
  if (std::fclose(file.release()) != 0)
    throw InputError(path.string(), std::string("write failed: ") + std::strerror(errno));
}

}  // namespace stylecast::data
