// BVH reader: one pass over the whole buffer, no iostreams, numbers via std::from_chars.
// Every way a file can be wrong ends in an InputError naming the source and line; nothing
// is sized from a declared count before the text proves it can hold that much.
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <unordered_set>

#include "channel_map.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::bvh {
namespace {

// Motion capture values are centimetres or degrees; anything beyond this is a corrupt file
// (and would turn into inf or garbage once squared in FK or a loss).
constexpr double kMaxMagnitude = 1e9;
constexpr std::size_t kMaxShownToken = 40;

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }
inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const char x = a[i] >= 'A' && a[i] <= 'Z' ? static_cast<char>(a[i] - 'A' + 'a') : a[i];
    const char y = b[i] >= 'A' && b[i] <= 'Z' ? static_cast<char>(b[i] - 'A' + 'a') : b[i];
    if (x != y) return false;
  }
  return true;
}

/// A token as it may appear in a message: quoted, shortened, control bytes replaced, so a
/// binary file cannot garble the terminal.
std::string shown(std::string_view token) {
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < kMaxShownToken; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    out += (c < 0x20 || c >= 0x7f) ? '?' : static_cast<char>(c);
  }
  if (token.size() > kMaxShownToken) out += "...";
  return out + "'";
}

std::optional<Channel> channel_from_name(std::string_view name) {
  static constexpr std::string_view kNames[] = {"Xposition", "Yposition", "Zposition",
                                                "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (iequals(name, kNames[i])) return static_cast<Channel>(i);
  return std::nullopt;
}

enum class NumberStatus { kOk, kBad, kOutOfRange };

/// Parses a number filling [first, last) exactly. Accepts a leading '+' (some exporters
/// write it); rejects inf, nan and magnitudes over kMaxMagnitude.
NumberStatus parse_number(const char* first, const char* last, double& value) {
  if (first != last && *first == '+' && last - first > 1 && first[1] != '-') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (ec != std::errc() || ptr != last) return NumberStatus::kBad;
  if (std::isnan(value)) return NumberStatus::kBad;
  if (!(std::fabs(value) <= kMaxMagnitude)) return NumberStatus::kOutOfRange;
  return NumberStatus::kOk;
}

/// The common case of motion data, "[-]digits[.digits]" with at most 19 digits whose value
/// as an integer m is below 2^53: then m and 10^k are exact doubles and one IEEE division
/// gives the correctly rounded result (Clinger's fast path), the same double from_chars
/// returns. Anything else returns nullptr for from_chars to handle.
inline const char* parse_plain_decimal(const char* p, const char* end, double& value) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,
                                      1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19};
  const bool negative = p != end && *p == '-';
  if (negative) ++p;
  std::uint64_t mantissa = 0;
  int digits = 0;
  int fraction_digits = 0;
  const char* const start = p;
  while (p != end && static_cast<unsigned char>(*p - '0') < 10) {
    mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
    ++p;
  }
  digits = static_cast<int>(p - start);
  if (p != end && *p == '.') {
    ++p;
    const char* const fraction_start = p;
    while (p != end && static_cast<unsigned char>(*p - '0') < 10) {
      mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
      ++p;
    }
    fraction_digits = static_cast<int>(p - fraction_start);
    digits += fraction_digits;
  }
  if (digits == 0 || digits > 19 || mantissa > (std::uint64_t{1} << 53)) return nullptr;
  if (p != end && (*p == 'e' || *p == 'E')) return nullptr;
  const double magnitude = static_cast<double>(mantissa) / kPow10[fraction_digits];
  value = negative ? -magnitude : magnitude;
  return p;
}

class Parser {
 public:
  Parser(std::string_view text, const std::string& source)
      : source_(source), p_(text.data()), end_(text.data() + text.size()) {}

  Motion run() {
    skip_bom();
    parse_hierarchy();
    parse_motion_header();
    parse_frames();
    motion_.skeleton.translation_joint = detail::detect_translation_joint(motion_);
    return std::move(motion_);
  }

 private:
  struct Token {
    std::string_view text;  // empty at the end of the input
    std::size_t line;
  };

  [[noreturn]] void fail(std::size_t line, const std::string& message) const {
    throw InputError(source_, line, message);
  }

  void skip_bom() {
    if (end_ - p_ >= 3 && std::memcmp(p_, "\xEF\xBB\xBF", 3) == 0) p_ += 3;
  }

  Token next() {
    while (p_ != end_ && is_space(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    if (p_ == end_) return {{}, last_line_};
    last_line_ = line_;
    const char* start = p_;
    if (*p_ == '{' || *p_ == '}') {
      ++p_;
    } else {
      while (p_ != end_ && !is_space(*p_) && *p_ != '{' && *p_ != '}') ++p_;
    }
    return {{start, static_cast<std::size_t>(p_ - start)}, line_};
  }

  std::string joint_label(int joint) const { return "joint " + shown(motion_.skeleton.joint_names[joint]); }

  // Messages are built only on failure: `context` and `what` are callables returning them.
  template <typename Context>
  void expect(std::string_view keyword, const Context& context) {
    const Token t = next();
    if (t.text.empty()) fail(t.line, "unexpected end of file: expected '" + std::string(keyword) + "' " + context());
    if (!iequals(t.text, keyword))
      fail(t.line, "expected '" + std::string(keyword) + "' " + context() + ", got " + shown(t.text));
  }

  template <typename What>
  double number_token(const What& what) {
    const Token t = next();
    if (t.text.empty()) fail(t.line, "unexpected end of file: expected " + what());
    double value = 0.0;
    switch (parse_number(t.text.data(), t.text.data() + t.text.size(), value)) {
      case NumberStatus::kOk:
        return value;
      case NumberStatus::kOutOfRange:
        fail(t.line, "number " + shown(t.text) + " out of range (|x| > 1e9) in " + what());
      case NumberStatus::kBad:
        break;
    }
    fail(t.line, "bad number " + shown(t.text) + ", expected " + what());
  }

  Eigen::Vector3d offset_values(int joint, bool end_site) {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i)
      v[i] = number_token([&] { return "3 OFFSET values of " + owner_label(joint, end_site); });
    return v;
  }

  std::string owner_label(int joint, bool end_site) const {
    return end_site ? "the End Site of " + joint_label(joint) : joint_label(joint);
  }

  int add_joint(int parent) {
    const Token name = next();
    if (name.text.empty()) fail(name.line, "unexpected end of file: expected a joint name");
    if (name.text == "{" || name.text == "}") fail(name.line, "joint without a name before " + shown(name.text));
    if (!names_.insert(name.text).second) fail(name.line, "duplicate joint name " + shown(name.text));
    auto& sk = motion_.skeleton;
    sk.joint_names.emplace_back(name.text);
    sk.parents.push_back(parent);
    sk.offsets.emplace_back(Eigen::Vector3d::Zero());
    sk.end_sites.emplace_back(std::nullopt);
    sk.rotation_orders.push_back(kinematics::EulerOrder::kZXY);
    motion_.joint_channels.emplace_back();
    has_offset_.push_back(false);
    has_channels_.push_back(false);
    const int joint = sk.joint_count() - 1;
    expect("{", [&] { return "after the name of " + joint_label(joint); });
    return joint;
  }

  void parse_channels(int joint, std::size_t line) {
    if (has_channels_[joint]) fail(line, "second CHANNELS line for " + joint_label(joint));
    has_channels_[joint] = true;
    const Token count_token = next();
    if (count_token.text.empty()) fail(count_token.line, "unexpected end of file: expected the CHANNELS count");
    int count = -1;
    const auto [ptr, ec] =
        std::from_chars(count_token.text.data(), count_token.text.data() + count_token.text.size(), count);
    if (ec != std::errc() || ptr != count_token.text.data() + count_token.text.size() || count < 0)
      fail(count_token.line, "bad CHANNELS count " + shown(count_token.text) + " for " + joint_label(joint));
    if (count > 6)
      fail(count_token.line,
           "CHANNELS " + std::to_string(count) + " for " + joint_label(joint) + ": a joint has at most 6 channels");
    ChannelList& list = motion_.joint_channels[joint];
    list.reserve(static_cast<std::size_t>(count));
    bool seen[6] = {};
    for (int i = 0; i < count; ++i) {
      const Token t = next();
      const auto channel = channel_from_name(t.text);
      if (!channel) {
        fail(line, "CHANNELS " + std::to_string(count) + " for " + joint_label(joint) + " lists " + std::to_string(i) +
                       " channel name" + (i == 1 ? "" : "s") + (t.text.empty() ? " before the end of the file" : "") +
                       (t.text.empty() ? "" : " (then " + shown(t.text) + ")"));
      }
      const int c = static_cast<int>(*channel);
      if (seen[c]) fail(t.line, "channel " + shown(t.text) + " listed twice for " + joint_label(joint));
      seen[c] = true;
      list.push_back(*channel);
    }
    if (const auto order = detail::rotation_order_of(list)) motion_.skeleton.rotation_orders[joint] = *order;
  }

  void parse_end_site(int joint, std::size_t line) {
    const Token site = next();
    if (!iequals(site.text, "Site"))
      fail(site.text.empty() ? line : site.line, "expected 'End Site' in " + joint_label(joint));
    auto& end_site = motion_.skeleton.end_sites[joint];
    if (end_site) fail(line, "second End Site for " + joint_label(joint));
    expect("{", [&] { return "after End Site of " + joint_label(joint); });
    expect("OFFSET", [&] { return "in " + owner_label(joint, true); });
    end_site = offset_values(joint, true);
    const Token close = next();
    if (close.text.empty())
      fail(close.line, "unexpected end of file inside " + owner_label(joint, true) + " (missing '}')");
    if (close.text != "}")
      fail(close.line, "expected '}' to close " + owner_label(joint, true) + ", got " + shown(close.text));
  }

  void parse_hierarchy() {
    const Token first = next();
    if (first.text.empty()) fail(0, "empty file: expected HIERARCHY");
    if (!iequals(first.text, "HIERARCHY"))
      fail(first.line, "expected HIERARCHY at the start of the file, got " + shown(first.text));
    expect("ROOT", [] { return std::string("after HIERARCHY"); });

    // An explicit stack instead of recursion: a hostile file may nest joints arbitrarily deep.
    std::vector<int> open{add_joint(-1)};
    while (!open.empty()) {
      const int joint = open.back();
      const Token t = next();
      if (t.text.empty())
        fail(t.line, "unexpected end of file inside " + joint_label(joint) + " (missing '}' or MOTION)");
      if (iequals(t.text, "OFFSET")) {
        if (has_offset_[joint]) fail(t.line, "second OFFSET for " + joint_label(joint));
        has_offset_[joint] = true;
        motion_.skeleton.offsets[joint] = offset_values(joint, false);
      } else if (iequals(t.text, "CHANNELS")) {
        parse_channels(joint, t.line);
      } else if (iequals(t.text, "JOINT")) {
        open.push_back(add_joint(joint));
      } else if (iequals(t.text, "End")) {
        parse_end_site(joint, t.line);
      } else if (t.text == "}") {
        if (!has_offset_[joint]) fail(t.line, joint_label(joint) + " has no OFFSET");
        open.pop_back();
      } else if (t.text == "{") {
        fail(t.line, "unexpected '{' in " + joint_label(joint) + " (unbalanced braces)");
      } else if (channel_from_name(t.text)) {
        fail(t.line, "channel name " + shown(t.text) + " outside a CHANNELS list in " + joint_label(joint) +
                         ": the CHANNELS count does not match the names");
      } else if (iequals(t.text, "MOTION") || iequals(t.text, "ROOT")) {
        fail(t.line, shown(t.text) + " inside " + joint_label(joint) + ": missing '}' (unbalanced braces)");
      } else {
        fail(t.line, "unknown keyword " + shown(t.text) + " in " + joint_label(joint) +
                         " (expected OFFSET, CHANNELS, JOINT, End Site or '}')");
      }
    }
  }

  void parse_motion_header() {
    const Token t = next();
    if (t.text.empty()) fail(t.line, "missing MOTION section after the HIERARCHY");
    if (t.text == "}") fail(t.line, "unexpected '}' after the ROOT joint (unbalanced braces)");
    if (iequals(t.text, "ROOT")) fail(t.line, "more than one ROOT: not supported");
    if (!iequals(t.text, "MOTION")) fail(t.line, "expected MOTION after the HIERARCHY, got " + shown(t.text));

    const Token frames = next();
    if (frames.text.empty()) fail(frames.line, "unexpected end of file: expected 'Frames:' after MOTION");
    if (!iequals(frames.text, "Frames:"))
      fail(frames.line, "expected 'Frames:' after MOTION, got " + shown(frames.text));
    const Token count = next();
    if (count.text.empty()) fail(frames.line, "unexpected end of file: expected the frame count after 'Frames:'");
    long long declared = -1;
    const auto [ptr, ec] = std::from_chars(count.text.data(), count.text.data() + count.text.size(), declared);
    if (ec == std::errc::result_out_of_range || (ec == std::errc() && declared > std::numeric_limits<int>::max()))
      fail(count.line, "frame count " + shown(count.text) + " is too large");
    if (ec != std::errc() || ptr != count.text.data() + count.text.size() || declared < 0)
      fail(count.line, "bad frame count " + shown(count.text) + " after 'Frames:'");
    declared_frames_ = static_cast<int>(declared);
    frames_line_ = count.line;

    expect("Frame", [] { return std::string("after the frame count"); });
    expect("Time:", [] { return std::string("after 'Frame'"); });
    const double frame_time = number_token([] { return std::string("the frame time in seconds"); });
    if (!(frame_time > 0.0)) fail(last_line_, "frame time must be positive, got " + std::to_string(frame_time));
    motion_.frame_time_s = frame_time;

    // The frames start on the next line.
    while (p_ != end_ && is_blank(*p_)) ++p_;
    if (p_ != end_ && *p_ != '\n') {
      const char* start = p_;
      while (p_ != end_ && !is_space(*p_)) ++p_;
      fail(line_, "unexpected " + shown({start, static_cast<std::size_t>(p_ - start)}) +
                      " after the frame time (frames start on the next line)");
    }
  }

  /// Slow path of parse_frames, only on error: says exactly what is wrong with the frame.
  [[noreturn]] void fail_frame(const char* line_begin, const char* line_end, int frame, int channel_count) const {
    int count = 0;
    const char* q = line_begin;
    while (true) {
      while (q != line_end && is_blank(*q)) ++q;
      if (q == line_end) break;
      const char* start = q;
      while (q != line_end && !is_blank(*q)) ++q;
      double value = 0.0;
      const NumberStatus status = parse_number(start, q, value);
      if (status != NumberStatus::kOk && count < channel_count) {
        const std::string where = "in frame " + std::to_string(frame + 1) + ", channel " + std::to_string(count + 1) +
                                  " (" + channel_label(count) + ")";
        if (status == NumberStatus::kOutOfRange)
          fail(line_, "value " + shown({start, static_cast<std::size_t>(q - start)}) + " " + where +
                          " out of range (|x| > 1e9)");
        fail(line_, "bad number " + shown({start, static_cast<std::size_t>(q - start)}) + " " + where);
      }
      ++count;
    }
    fail(line_, "expected " + std::to_string(channel_count) + " channel values in frame " + std::to_string(frame + 1) +
                    ", got " + std::to_string(count));
  }

  std::string channel_label(int column) const {
    const auto& channels = motion_.joint_channels;
    for (std::size_t j = 0; j < channels.size(); ++j) {
      if (column < static_cast<int>(channels[j].size()))
        return motion_.skeleton.joint_names[j] + " " + std::string(to_string(channels[j][column]));
      column -= static_cast<int>(channels[j].size());
    }
    return "?";
  }

  void parse_frames() {
    const int channel_count = motion_.channel_count();
    if (channel_count == 0) fail(frames_line_, "the HIERARCHY declares no channels: nothing to animate");

    // A frame of C values takes at least 2C bytes (digit + separator or newline), so the
    // remaining text bounds the frames it can hold: a huge "Frames:" never allocates more
    // than the file itself could fill.
    const auto remaining = static_cast<std::size_t>(end_ - p_);
    const std::size_t max_rows = (remaining + 1) / (2 * static_cast<std::size_t>(channel_count));
    const auto rows =
        static_cast<Eigen::Index>(std::min<std::size_t>(static_cast<std::size_t>(declared_frames_), max_rows));
    motion_.channels.resize(rows, channel_count);
    double* out = motion_.channels.data();

    std::size_t last_frame_line = last_line_;  // the Frame Time line
    for (int frame = 0; frame < declared_frames_; ++frame) {
      // Blank lines between frames are tolerated (some exporters end with several).
      while (p_ != end_ && is_space(*p_)) {
        if (*p_ == '\n') ++line_;
        ++p_;
      }
      if (p_ == end_)
        fail(last_frame_line, "file ends after " + std::to_string(frame) + " of " + std::to_string(declared_frames_) +
                                  " frames (Frames: " + std::to_string(declared_frames_) + ")");
      const char* line_begin = p_;
      const char* line_end = static_cast<const char*>(std::memchr(p_, '\n', remaining_bytes()));
      if (line_end == nullptr) line_end = end_;
      // Past the bound, this line cannot hold a whole frame: fail_frame says what it lacks.
      if (frame >= rows) fail_frame(line_begin, line_end, frame, channel_count);

      double* row = out + static_cast<std::ptrdiff_t>(frame) * channel_count;
      int count = 0;
      const char* q = line_begin;
      while (true) {
        while (q != line_end && is_blank(*q)) ++q;
        if (q == line_end) break;
        if (count == channel_count) fail_frame(line_begin, line_end, frame, channel_count);
        double value;
        const char* ptr = parse_plain_decimal(q, line_end, value);
        if (ptr == nullptr) {
          // Exponents, long mantissas, '+' signs: parse_number's rules, inlined.
          const char* first = *q == '+' ? q + 1 : q;
          const auto result = std::from_chars(first, line_end, value);
          if (result.ec != std::errc() || (first != q && *first == '-'))
            fail_frame(line_begin, line_end, frame, channel_count);
          ptr = result.ptr;
        }
        if ((ptr != line_end && !is_blank(*ptr)) || !(std::fabs(value) <= kMaxMagnitude))
          fail_frame(line_begin, line_end, frame, channel_count);
        row[count++] = value;
        q = ptr;
      }
      if (count != channel_count) fail_frame(line_begin, line_end, frame, channel_count);
      last_frame_line = line_;
      p_ = line_end;
    }

    while (p_ != end_ && is_space(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    if (p_ != end_)
      fail(line_, "more frame lines than declared (Frames: " + std::to_string(declared_frames_) +
                      "): unexpected data after frame " + std::to_string(declared_frames_));
  }

  std::size_t remaining_bytes() const { return static_cast<std::size_t>(end_ - p_); }

  const std::string& source_;
  const char* p_;
  const char* end_;
  std::size_t line_ = 1;       // line of p_
  std::size_t last_line_ = 1;  // line of the last token read: where "end of file" errors point
  Motion motion_;
  std::unordered_set<std::string_view> names_;
  std::vector<bool> has_offset_;
  std::vector<bool> has_channels_;
  int declared_frames_ = 0;
  std::size_t frames_line_ = 0;
};

}  // namespace

Motion parse(std::string_view text, const std::string& source) { return Parser(text, source).run(); }

Motion read_file(const std::filesystem::path& path) {
  const std::string source = path.string();
  std::FILE* file = std::fopen(source.c_str(), "rb");
  if (file == nullptr) throw InputError(source, std::string("cannot open: ") + std::strerror(errno));
  std::string text;
  char buffer[1 << 16];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, file)) > 0) text.append(buffer, n);
  const int read_errno = std::ferror(file) != 0 ? errno : 0;
  std::fclose(file);
  if (read_errno != 0) throw InputError(source, std::string("cannot read: ") + std::strerror(read_errno));
  return parse(text, source);
}

}  // namespace stylecast::bvh
