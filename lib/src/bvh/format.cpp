// BVH writer: tab-indented hierarchy, numbers as short text that parses back to the same
// double, so read -> write -> read is exact.
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_set>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::bvh {
namespace {

// Longest shortest-round-trip double: "-2.2250738585072014e-308" (24) plus a separator.
constexpr std::size_t kMaxNumberChars = 25;

/// Writes `value` at `p` (room for kMaxNumberChars) and returns the end. Exact: the text
/// parses back to the same double. Values with at most 6 decimals (every value read from a
/// "%.6f" file) take an integer fast path; the rest go to std::to_chars' shortest form.
char* write_number(char* p, char* limit, double value) {
  // |value| <= 1e9 keeps value * 1e6 below 2^53, where the scaled integer is exact.
  if (std::fabs(value) <= 1e9) {
    const double scaled = std::nearbyint(value * 1e6);
    // Division of exact doubles rounds correctly, as parsing the decimal text does: when it
    // lands on `value`, the 6-decimal text round-trips.
    if (scaled / 1e6 == value) {
      if (std::signbit(value)) *p++ = '-';
      const auto magnitude = static_cast<std::uint64_t>(std::fabs(scaled));
      p = std::to_chars(p, limit, magnitude / 1000000).ptr;
      auto fraction = static_cast<std::uint32_t>(magnitude % 1000000);
      if (fraction != 0) {
        int digits = 6;
        while (fraction % 10 == 0) {
          fraction /= 10;
          --digits;
        }
        *p++ = '.';
        for (int i = digits - 1; i >= 0; --i) {
          p[i] = static_cast<char>('0' + fraction % 10);
          fraction /= 10;
        }
        p += digits;
      }
      return p;
    }
  }
  return std::to_chars(p, limit, value).ptr;
}

void append_number(std::string& out, double value) {
  char buffer[kMaxNumberChars + 7];
  out.append(buffer, static_cast<std::size_t>(write_number(buffer, buffer + sizeof buffer, value) - buffer));
}

void append_vector(std::string& out, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(v[i])) throw std::invalid_argument("bvh::format: non-finite OFFSET");
    out += ' ';
    append_number(out, v[i]);
  }
}

bool valid_name(const std::string& name) {
  if (name.empty() || name == "{" || name == "}") return false;
  for (const char c : name)
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f' || c == '{' || c == '}') return false;
  return true;
}

}  // namespace

std::string format(const Motion& motion) {
  const kinematics::Skeleton& skeleton = motion.skeleton;
  const int joints = skeleton.joint_count();
  if (joints == 0) throw std::invalid_argument("bvh::format: the skeleton has no joints");
  if (static_cast<int>(skeleton.parents.size()) != joints || static_cast<int>(skeleton.offsets.size()) != joints ||
      static_cast<int>(motion.joint_channels.size()) != joints)
    throw std::invalid_argument("bvh::format: parents, offsets and joint_channels must have one entry per joint");
  if (motion.channels.cols() != motion.channel_count())
    throw std::invalid_argument("bvh::format: channels has " + std::to_string(motion.channels.cols()) +
                                " columns, the joints declare " + std::to_string(motion.channel_count()));

  std::vector<std::vector<int>> children(static_cast<std::size_t>(joints));
  std::unordered_set<std::string_view> names;  // the parser rejects a file with repeated names
  for (int j = 0; j < joints; ++j) {
    if (!names.insert(skeleton.joint_names[static_cast<std::size_t>(j)]).second)
      throw std::invalid_argument("bvh::format: joint name '" + skeleton.joint_names[static_cast<std::size_t>(j)] +
                                  "' appears twice");
    const int parent = skeleton.parents[static_cast<std::size_t>(j)];
    if ((j == 0) != (parent < 0) || parent >= j)
      throw std::invalid_argument("bvh::format: joints must be in topological order with one root, joint 0");
    if (parent >= 0) children[static_cast<std::size_t>(parent)].push_back(j);
    if (!valid_name(skeleton.joint_names[static_cast<std::size_t>(j)]))
      throw std::invalid_argument("bvh::format: joint name '" + skeleton.joint_names[static_cast<std::size_t>(j)] +
                                  "' is empty or contains whitespace or braces");
  }
  const bool has_end_sites = static_cast<int>(skeleton.end_sites.size()) == joints;

  std::string out;
  out.reserve(static_cast<std::size_t>(joints) * 160 + static_cast<std::size_t>(motion.channels.size()) * 11 + 64);
  out += "HIERARCHY\n";

  // Depth-first, children in index order: the order the parser numbers joints in. A
  // skeleton numbered otherwise gets its columns permuted to match the written order.
  std::vector<int> written;  // joints in file order
  written.reserve(static_cast<std::size_t>(joints));
  struct Open {
    int joint;
    std::size_t next_child;
  };
  std::vector<Open> stack{{0, 0}};
  auto open_joint = [&](int joint, std::size_t depth) {
    const std::string indent(depth, '\t');
    out += indent;
    out += depth == 0 ? "ROOT " : "JOINT ";
    out += skeleton.joint_names[static_cast<std::size_t>(joint)];
    out += '\n';
    out += indent;
    out += "{\n";
    out += indent;
    out += "\tOFFSET";
    append_vector(out, skeleton.offsets[static_cast<std::size_t>(joint)]);
    out += '\n';
    const ChannelList& channels = motion.joint_channels[static_cast<std::size_t>(joint)];
    out += indent;
    out += "\tCHANNELS ";
    out += std::to_string(channels.size());
    for (const Channel c : channels) {
      out += ' ';
      out += to_string(c);
    }
    out += '\n';
    written.push_back(joint);
  };
  open_joint(0, 0);
  while (!stack.empty()) {
    Open& top = stack.back();
    const auto& kids = children[static_cast<std::size_t>(top.joint)];
    const std::size_t depth = stack.size();  // of a child of top
    if (top.next_child < kids.size()) {
      const int child = kids[top.next_child++];
      open_joint(child, depth);
      stack.push_back({child, 0});
      continue;
    }
    const std::string indent(depth - 1, '\t');
    if (has_end_sites && skeleton.end_sites[static_cast<std::size_t>(top.joint)]) {
      out += indent;
      out += "\tEnd Site\n";
      out += indent;
      out += "\t{\n";
      out += indent;
      out += "\t\tOFFSET";
      append_vector(out, *skeleton.end_sites[static_cast<std::size_t>(top.joint)]);
      out += '\n';
      out += indent;
      out += "\t}\n";
    }
    out += indent;
    out += "}\n";
    stack.pop_back();
  }

  // Column of each written channel, only needed when the file order differs from the index order.
  std::vector<int> columns;
  bool identity = true;
  for (int i = 0; i < joints; ++i) identity = identity && written[static_cast<std::size_t>(i)] == i;
  if (!identity) {
    for (const int joint : written) {
      const int first = motion.first_channel(joint);
      const int count = static_cast<int>(motion.joint_channels[static_cast<std::size_t>(joint)].size());
      for (int c = 0; c < count; ++c) columns.push_back(first + c);
    }
  }

  out += "MOTION\nFrames: ";
  out += std::to_string(motion.frame_count());
  out += "\nFrame Time: ";
  append_number(out, motion.frame_time_s);
  out += '\n';

  // Rows are written straight into the string's buffer: to_chars needs no intermediate copy.
  const auto channel_count = static_cast<std::size_t>(motion.channels.cols());
  const std::size_t row_bound = channel_count * kMaxNumberChars + 1;
  std::size_t size = out.size();
  for (Eigen::Index f = 0; f < motion.channels.rows(); ++f) {
    if (out.size() < size + row_bound) out.resize(std::max(out.size() * 2, size + row_bound));
    char* p = out.data() + size;
    char* const limit = out.data() + out.size();
    const double* row = motion.channels.row(f).data();
    for (std::size_t c = 0; c < channel_count; ++c) {
      const double value = identity ? row[c] : row[columns[c]];
      if (!std::isfinite(value))
        throw std::invalid_argument("bvh::format: non-finite channel value in frame " + std::to_string(f));
      if (c > 0) *p++ = ' ';
      p = write_number(p, limit, value);
    }
    *p++ = '\n';
    size = static_cast<std::size_t>(p - out.data());
  }
  out.resize(size);
  return out;
}

void write_file(const std::filesystem::path& path, const Motion& motion) {
  const std::string text = format(motion);
  const std::string name = path.string();
  std::FILE* file = std::fopen(name.c_str(), "wb");
  if (file == nullptr) throw InputError(name, std::string("cannot write: ") + std::strerror(errno));
  const bool written = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed) throw InputError(name, std::string("write failed: ") + std::strerror(errno));
}

}  // namespace stylecast::bvh
