// Every malformed BVH throws InputError naming the source and the offending line, and no
// input (truncated, mutated, binary) crashes, hangs or allocates past the file's size.
#include <gtest/gtest.h>

#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::bvh {
namespace {

// Line numbers below refer to this text.
const std::vector<std::string> kLines = {
    "HIERARCHY",                                                                 // 1
    "ROOT Hips",                                                                 // 2
    "{",                                                                         // 3
    "\tOFFSET 0 90 0",                                                           // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",  // 5
    "\tJOINT Head",                                                              // 6
    "\t{",                                                                       // 7
    "\t\tOFFSET 0 60 0",                                                         // 8
    "\t\tCHANNELS 3 Zrotation Xrotation Yrotation",                              // 9
    "\t\tEnd Site",                                                              // 10
    "\t\t{",                                                                     // 11
    "\t\t\tOFFSET 0 10 0",                                                       // 12
    "\t\t}",                                                                     // 13
    "\t}",                                                                       // 14
    "}",                                                                         // 15
    "MOTION",                                                                    // 16
    "Frames: 3",                                                                 // 17
    "Frame Time: 0.0333333",                                                     // 18
    "1 2 3 4 5 6 7 8 9",                                                         // 19
    "1 2 3 4 5 6 7 8 9",                                                         // 20
    "1 2 3 4 5 6 7 8 9",                                                         // 21
};

std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& line : lines) out += line + "\n";
  return out;
}

/// The text with line `n` (1-based) replaced; "\x7f" deletes it.
std::string with_line(std::size_t n, const std::string& replacement) {
  std::vector<std::string> lines = kLines;
  if (replacement == "\x7f")
    lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(n - 1));
  else
    lines[n - 1] = replacement;
  return join(lines);
}

/// The first `n` lines.
std::string first_lines(std::size_t n) {
  return join(std::vector<std::string>(kLines.begin(), kLines.begin() + static_cast<std::ptrdiff_t>(n)));
}

void expect_input_error(const std::string& text, std::size_t line, const std::string& fragment) {
  try {
    parse(text, "walk_003.bvh");
    ADD_FAILURE() << "no InputError; expected line " << line << ": " << fragment;
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "walk_003.bvh");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(e.message().find(fragment), std::string::npos) << "message: " << e.what() << "\nexpected: " << fragment;
    const std::string prefix = line > 0 ? "walk_003.bvh:" + std::to_string(line) + ": " : "walk_003.bvh: ";
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InputError, got " << typeid(e).name() << ": " << e.what();
  }
}

TEST(BvhMalformed, BaseTextIsValid) {
  const Motion sut = parse(join(kLines), "walk_003.bvh");
  EXPECT_EQ(sut.frame_count(), 3);
  EXPECT_EQ(sut.channel_count(), 9);
}

TEST(BvhMalformed, EmptyFile) { expect_input_error("", 0, "empty file"); }

TEST(BvhMalformed, MissingHierarchyKeyword) { expect_input_error(with_line(1, "\x7f"), 1, "expected HIERARCHY"); }

TEST(BvhMalformed, TruncatedInsideTheHierarchy) {
  expect_input_error(first_lines(9), 9, "unexpected end of file inside joint 'Head'");
}

TEST(BvhMalformed, TruncatedInsideAnOffset) {
  expect_input_error(first_lines(7) + "\t\tOFFSET 0 60", 8, "expected 3 OFFSET values of joint 'Head'");
}

TEST(BvhMalformed, TruncatedInsideAnEndSite) { expect_input_error(first_lines(12), 12, "missing '}'"); }

TEST(BvhMalformed, FileEndsBeforeTheDeclaredFrames) {
  expect_input_error(first_lines(20), 20, "file ends after 2 of 3 frames");
}

TEST(BvhMalformed, FileEndsAfterTheFrameTime) {
  expect_input_error(first_lines(18), 18, "file ends after 0 of 3 frames");
}

TEST(BvhMalformed, TruncatedLastFrameLine) {
  expect_input_error(first_lines(20) + "1 2 3 4 5 6 7", 21, "expected 9 channel values in frame 3, got 7");
}

TEST(BvhMalformed, FrameWithTooManyValues) {
  expect_input_error(with_line(20, "1 2 3 4 5 6 7 8 9 10"), 20, "expected 9 channel values in frame 2, got 10");
}

TEST(BvhMalformed, EmptyFrameLineCountsAsNothingSoTheFileIsShort) {
  // Blank lines are skipped, so a frame that is missing shows as a missing last frame.
  expect_input_error(with_line(20, ""), 21, "file ends after 2 of 3 frames");
}

TEST(BvhMalformed, ChannelsCountOverSix) {
  expect_input_error(with_line(5, "\tCHANNELS 7 Xposition Yposition Zposition Zrotation Xrotation Yrotation Xposition"),
                     5, "CHANNELS 7 for joint 'Hips': a joint has at most 6 channels");
}

TEST(BvhMalformed, ChannelsCountAboveTheNamesListed) {
  expect_input_error(with_line(9, "\t\tCHANNELS 6 Zrotation Xrotation Yrotation"), 9,
                     "CHANNELS 6 for joint 'Head' lists 3 channel names (then 'End')");
}

TEST(BvhMalformed, ChannelsCountBelowTheNamesListed) {
  expect_input_error(with_line(9, "\t\tCHANNELS 2 Zrotation Xrotation Yrotation"), 9,
                     "channel name 'Yrotation' outside a CHANNELS list in joint 'Head'");
}

TEST(BvhMalformed, UnknownChannelName) {
  expect_input_error(with_line(9, "\t\tCHANNELS 3 Zrotation Xrotation Wrotation"), 9,
                     "lists 2 channel names (then 'Wrotation')");
}

TEST(BvhMalformed, ChannelListedTwice) {
  expect_input_error(with_line(9, "\t\tCHANNELS 3 Zrotation Xrotation Zrotation"), 9,
                     "channel 'Zrotation' listed twice for joint 'Head'");
}

TEST(BvhMalformed, BadChannelsCount) {
  expect_input_error(with_line(9, "\t\tCHANNELS three Zrotation Xrotation Yrotation"), 9, "bad CHANNELS count 'three'");
  expect_input_error(with_line(9, "\t\tCHANNELS -3 Zrotation Xrotation Yrotation"), 9, "bad CHANNELS count '-3'");
}

TEST(BvhMalformed, SecondChannelsLine) {
  expect_input_error(with_line(8, "\t\tCHANNELS 1 Xposition"), 9, "second CHANNELS line for joint 'Head'");
}

TEST(BvhMalformed, BadNumberInOffset) {
  expect_input_error(with_line(8, "\t\tOFFSET 0 6O 0"), 8, "bad number '6O', expected 3 OFFSET values of joint 'Head'");
}

TEST(BvhMalformed, BadNumbersInFrames) {
  expect_input_error(with_line(20, "1 2 3 4 5 x 7 8 9"), 20, "bad number 'x' in frame 2, channel 6 (Hips Yrotation)");
  expect_input_error(with_line(19, "1 2 3 4 5 6 7 1.2.3 9"), 19,
                     "bad number '1.2.3' in frame 1, channel 8 (Head Xrotation)");
  expect_input_error(with_line(21, "1 2 3 4 5 6 7 8 9,"), 21, "bad number '9,'");
  expect_input_error(with_line(21, "1 2 3 4 5 6 7 8 +-9"), 21, "bad number '+-9'");
  expect_input_error(with_line(21, "1 2 3 4 5 6 7 8 0x10"), 21, "bad number '0x10'");
  expect_input_error(with_line(21, "1 2 3 4 5 6 7 8 nan"), 21, "bad number 'nan'");
}

TEST(BvhMalformed, HugeAndInfiniteNumbers) {
  expect_input_error(with_line(19, "1e12 2 3 4 5 6 7 8 9"), 19,
                     "value '1e12' in frame 1, channel 1 (Hips Xposition) out of range");
  expect_input_error(with_line(19, "1 2 3 4 5 6 7 8 -1e400"), 19, "out of range");
  expect_input_error(with_line(19, "1 2 3 inf 5 6 7 8 9"), 19, "value 'inf'");
  expect_input_error(with_line(19, "1 2 3 -infinity 5 6 7 8 9"), 19, "value '-infinity'");
  expect_input_error(with_line(12, "\t\t\tOFFSET 0 1e10 0"), 12, "number '1e10' out of range (|x| > 1e9)");
  expect_input_error(with_line(12, "\t\t\tOFFSET 0 NaN 0"), 12, "bad number 'NaN'");
}

TEST(BvhMalformed, MissingClosingBrace) {
  expect_input_error(with_line(14, "\x7f"), 15, "'MOTION' inside joint 'Hips': missing '}'");
}

TEST(BvhMalformed, ExtraClosingBrace) {
  expect_input_error(with_line(15, "}\n}"), 16, "unexpected '}' after the ROOT joint");
}

TEST(BvhMalformed, StrayOpeningBrace) {
  expect_input_error(with_line(8, "\t\t{"), 8, "unexpected '{' in joint 'Head'");
}

TEST(BvhMalformed, MissingMotionSection) { expect_input_error(first_lines(15), 15, "missing MOTION section"); }

TEST(BvhMalformed, SomethingElseInsteadOfMotion) {
  expect_input_error(with_line(16, "MOVES"), 16, "expected MOTION after the HIERARCHY, got 'MOVES'");
}

TEST(BvhMalformed, MissingFramesLine) {
  expect_input_error(with_line(17, "\x7f"), 17, "expected 'Frames:' after MOTION, got 'Frame'");
  expect_input_error(first_lines(16), 16, "expected 'Frames:'");
}

TEST(BvhMalformed, BadFrameCount) {
  expect_input_error(with_line(17, "Frames: -3"), 17, "bad frame count '-3'");
  expect_input_error(with_line(17, "Frames: three"), 17, "bad frame count 'three'");
  expect_input_error(with_line(17, "Frames: 2.5"), 17, "bad frame count '2.5'");
}

TEST(BvhMalformed, AbsurdFrameCountIsRejectedWithoutAllocating) {
  expect_input_error(with_line(17, "Frames: 999999999999"), 17, "frame count '999999999999' is too large");
  expect_input_error(with_line(17, "Frames: 99999999999999999999999"), 17, "is too large");
  // Fits an int, but 2e9 x 9 doubles would be 144 GB: the text's size bounds the allocation.
  expect_input_error(with_line(17, "Frames: 2000000000"), 21, "file ends after 3 of 2000000000 frames");
}

TEST(BvhMalformed, MoreFrameLinesThanDeclared) {
  expect_input_error(with_line(17, "Frames: 2"), 21, "more frame lines than declared (Frames: 2)");
  expect_input_error(with_line(17, "Frames: 0"), 19, "more frame lines than declared (Frames: 0)");
}

TEST(BvhMalformed, BadFrameTime) {
  expect_input_error(with_line(18, "Frame Tme: 0.03"), 18, "expected 'Time:' after 'Frame', got 'Tme:'");
  expect_input_error(with_line(18, "Frame Time: 0"), 18, "frame time must be positive");
  expect_input_error(with_line(18, "Frame Time: soon"), 18, "bad number 'soon', expected the frame time");
  expect_input_error(with_line(18, "Frame Time: 0.03 1 2 3"), 18, "unexpected '1' after the frame time");
}

TEST(BvhMalformed, UnknownKeyword) {
  expect_input_error(with_line(8, "\t\tOFFSETS 0 60 0"), 8, "unknown keyword 'OFFSETS' in joint 'Head'");
}

TEST(BvhMalformed, DuplicateJointName) {
  expect_input_error(with_line(6, "\tJOINT Hips"), 6, "duplicate joint name 'Hips'");
}

TEST(BvhMalformed, JointWithoutName) { expect_input_error(with_line(6, "\tJOINT"), 7, "joint without a name"); }

TEST(BvhMalformed, JointWithoutOffset) { expect_input_error(with_line(8, "\x7f"), 13, "joint 'Head' has no OFFSET"); }

TEST(BvhMalformed, SecondOffset) {
  expect_input_error(with_line(9, "\t\tOFFSET 1 2 3"), 9, "second OFFSET for joint 'Head'");
}

TEST(BvhMalformed, EndSiteProblems) {
  expect_input_error(with_line(10, "\t\tEnd Sight"), 10, "expected 'End Site' in joint 'Head'");
  expect_input_error(with_line(12, "\t\t\tOFFSET 0 10 0 0"), 12,
                     "expected '}' to close the End Site of joint 'Head', got '0'");
  expect_input_error(with_line(13, "\t\t}\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}"), 14,
                     "second End Site for joint 'Head'");
}

TEST(BvhMalformed, SecondRoot) { expect_input_error(with_line(15, "}\nROOT Other\n{\n}"), 16, "more than one ROOT"); }

TEST(BvhMalformed, NoChannelsAtAll) {
  std::vector<std::string> lines = kLines;
  lines[4] = "\tCHANNELS 0";
  lines[8] = "\t\tCHANNELS 0";
  expect_input_error(join(lines), 17, "declares no channels");
}

TEST(BvhMalformed, ControlBytesInMessagesAreReplaced) {
  try {
    parse(with_line(8, std::string("\t\tOFF\x01\x1b[2J 0 60 0")), "x.bvh");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find('\x1b'), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("'OFF??[2J'"), std::string::npos) << e.what();
  }
}

/// Parses and accepts either a Motion or an InputError naming the source; anything else
/// (another exception, a crash under the sanitizers, a hang) fails the test.
void parse_or_input_error(const std::string& text, const char* what) {
  try {
    const Motion m = parse(text, "fuzz.bvh");
    EXPECT_EQ(m.channels.cols(), m.channel_count()) << what;
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "fuzz.bvh") << what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": " << typeid(e).name() << " " << e.what();
  }
}

TEST(BvhMalformed, EveryTruncationIsAnErrorOrAValidPrefix) {
  const std::string text = join(kLines);
  for (std::size_t n = 0; n < text.size(); ++n) {
    const std::string prefix = text.substr(0, n);
    try {
      parse(prefix, "cut.bvh");
      // Only cuts inside the final line's trailing whitespace may parse.
      EXPECT_GE(n, text.size() - 1) << "prefix of " << n << " bytes parsed";
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), "cut.bvh");
      EXPECT_GE(e.line(), n > 0 ? 1u : 0u);
    }
  }
}

TEST(BvhMalformed, RandomMutationsNeverCrash) {
  const std::string text = join(kLines);
  static const char kAlphabet[] = "{}0123456789.-+eE \t\r\n\0\xff:ROOTJOINTEndSiteOFFSETCHANNELSMOTIONFrames";
  const std::string alphabet(kAlphabet, sizeof kAlphabet - 1);
  std::mt19937 rng(20240517);
  for (int trial = 0; trial < 3000; ++trial) {
    std::string mutated = text;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % mutated.size();
      switch (rng() % 3) {
        case 0:
          mutated[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          mutated.erase(at, 1 + rng() % 8);
          break;
        default:
          mutated.insert(at, 1, alphabet[rng() % alphabet.size()]);
          break;
      }
      if (mutated.empty()) mutated = "x";
    }
    parse_or_input_error(mutated, "mutation");
  }
  std::string binary(4096, '\0');
  for (char& c : binary) c = static_cast<char>(rng());
  parse_or_input_error(binary, "binary");
  parse_or_input_error("HIERARCHY\nROOT " + binary, "binary name");
}

}  // namespace
}  // namespace stylecast::bvh
