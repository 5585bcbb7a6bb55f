// The MCAP writer and reader: what is written reads back equal, the closed file has the
// structure the specification asks for (checked here byte by byte, independently of the
// reader), and a file cut short or damaged anywhere gives the messages before the damage and
// names it. The outside judge, npm's @mcap/core, is tests/integration/bag.
#include <gtest/gtest.h>

#include <unistd.h>
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "stylecast/bag/mcap.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::bag {
namespace {

namespace fs = std::filesystem;

class Scratch {
 public:
  Scratch() : dir_(fs::temp_directory_path() / ("stylecast_mcap_" + std::to_string(::getpid()) + "_" +
                                                ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    fs::create_directories(dir_);
  }
  ~Scratch() { fs::remove_all(dir_); }
  fs::path operator/(const std::string& name) const { return dir_ / name; }

 private:
  fs::path dir_;
};

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void write_all(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

std::uint64_t u64_at(const std::string& b, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t{static_cast<unsigned char>(b[at + i])} << (8 * i);
  return v;
}
std::uint32_t u32_at(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t{static_cast<unsigned char>(b[at + i])} << (8 * i);
  return v;
}

struct Written {
  std::vector<McapMessage> messages;
};

/// 600 messages on three channels of two schemas, 20 ms apart, in chunks of `chunk_bytes`.
Written write_sample(const fs::path& path, Compression compression, std::size_t chunk_bytes = 4096) {
  McapWriterOptions options;
  options.compression = compression;
  options.chunk_bytes = chunk_bytes;
  McapWriter w(path, options);
  const std::uint16_t a = w.add_schema("test.A", "protobuf", std::string("\x0a\x03" "abc", 5));
  const std::uint16_t b = w.add_schema("test.B", "protobuf", "descriptor");
  const std::vector<std::uint16_t> channels = {w.add_channel(a, "pose/S1", "protobuf"),
                                               w.add_channel(a, "pose/S2", "protobuf", {{"k", "v"}}),
                                               w.add_channel(b, "status/node", "protobuf")};
  Written out;
  std::mt19937 rng(3);
  for (int i = 0; i < 600; ++i) {
    McapMessage m;
    m.channel_id = channels[static_cast<std::size_t>(i) % 3];
    m.sequence = static_cast<std::uint32_t>(i / 3 + 1);
    m.log_time_ns = 1'700'000'000'000'000'000ull + static_cast<std::uint64_t>(i) * 20'000'000ull;
    m.publish_time_ns = m.log_time_ns - 1000;
    m.data.resize(static_cast<std::size_t>(rng() % 200));
    for (char& c : m.data) c = static_cast<char>(rng() % 7);  // compressible, with zero bytes
    w.write(m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data);
    out.messages.push_back(m);
  }
  w.add_metadata("stylecast.recording", {{"endpoints", "tcp://127.0.0.1:1"}});
  w.close();
  EXPECT_EQ(w.statistics().messages, 600u);
  return out;
}

std::vector<McapMessage> read_messages(McapReader& r) {
  std::vector<McapMessage> out;
  while (auto m = r.next()) out.push_back(std::move(*m));
  return out;
}

void expect_same(const McapMessage& a, const McapMessage& b) {
  EXPECT_EQ(a.channel_id, b.channel_id);
  EXPECT_EQ(a.sequence, b.sequence);
  EXPECT_EQ(a.log_time_ns, b.log_time_ns);
  EXPECT_EQ(a.publish_time_ns, b.publish_time_ns);
  EXPECT_EQ(a.data, b.data);
}

TEST(Mcap, WhatIsWrittenReadsBackEqualWithEitherCompression) {
  Scratch dir;
  for (Compression c : {Compression::kZstd, Compression::kNone}) {
    const fs::path p = dir / "sample.mcap";
    const Written w = write_sample(p, c);
    McapReader r(p);
    const std::vector<McapMessage> got = read_messages(r);
    ASSERT_EQ(got.size(), w.messages.size());
    for (std::size_t i = 0; i < got.size(); ++i) expect_same(got[i], w.messages[i]);
    EXPECT_TRUE(r.closed());
    EXPECT_EQ(r.damage(), "");
    EXPECT_GT(r.chunks(), 5u);
    EXPECT_EQ(r.library(), "stylecast 0.1.0");
    ASSERT_EQ(r.channels().size(), 3u);
    EXPECT_EQ(r.channels().at(1).topic, "pose/S2");
    EXPECT_EQ(r.channels().at(1).metadata.at("k"), "v");
    EXPECT_EQ(r.schema_of(r.channels().at(2))->name, "test.B");
    EXPECT_EQ(r.schema_of(r.channels().at(0))->data, std::string("\x0a\x03" "abc", 5));
    EXPECT_EQ(r.metadata().at("stylecast.recording").at("endpoints"), "tcp://127.0.0.1:1");
  }
}

// The layout of the end of the file, checked without the reader: magic, Footer offsets that
// land on records, Summary Offsets covering the groups, Statistics and both CRCs.
TEST(Mcap, TheClosedFileHasTheSummaryFooterAndCrcsOfTheSpecification) {
  Scratch dir;
  const fs::path p = dir / "sample.mcap";
  write_sample(p, Compression::kZstd);
  const std::string b = read_all(p);
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(b.size(), 100u);
  EXPECT_EQ(b.substr(0, 8), magic);
  EXPECT_EQ(b.substr(b.size() - 8), magic);
  const std::size_t footer = b.size() - 8 - (9 + 20);
  ASSERT_EQ(static_cast<unsigned char>(b[footer]), 0x02);
  EXPECT_EQ(u64_at(b, footer + 1), 20u);
  const std::uint64_t summary_start = u64_at(b, footer + 9), offsets_start = u64_at(b, footer + 17);
  const std::uint32_t summary_crc = u32_at(b, footer + 25);
  ASSERT_GT(summary_start, 0u);
  ASSERT_GT(offsets_start, summary_start);
  EXPECT_EQ(summary_crc, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(b.data() + summary_start),
                                                          static_cast<uInt>(footer + 25 - summary_start))));
  // Data End right before the summary, with the CRC of everything before it.
  const std::size_t data_end = summary_start - (9 + 4);
  ASSERT_EQ(static_cast<unsigned char>(b[data_end]), 0x0F);
  EXPECT_EQ(u32_at(b, data_end + 9),
            static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(data_end))));
  // Summary Offset records: each points at a run of records of its opcode.
  std::set<int> groups;
  for (std::size_t at = offsets_start; at < footer;) {
    ASSERT_EQ(static_cast<unsigned char>(b[at]), 0x0E);
    const int op = static_cast<unsigned char>(b[at + 9]);
    const std::uint64_t start = u64_at(b, at + 10), length = u64_at(b, at + 18);
    groups.insert(op);
    for (std::uint64_t r = start; r < start + length; r += 9 + u64_at(b, r + 1))
      ASSERT_EQ(static_cast<unsigned char>(b[r]), op) << "group " << op;
    if (op == 0x0B) {  // Statistics: message, schema and channel counts
      EXPECT_EQ(u64_at(b, start + 9), 600u);
      EXPECT_EQ(static_cast<unsigned char>(b[start + 17]), 2);
      EXPECT_EQ(u32_at(b, start + 19), 3u);
    }
    at += 9 + u64_at(b, at + 1);
  }
  EXPECT_EQ(groups, (std::set<int>{0x03, 0x04, 0x08, 0x0B, 0x0D}));
}

TEST(Mcap, AFileCutAnywhereGivesTheMessagesOfItsWholeChunksAndNamesTheCut) {
  Scratch dir;
  const fs::path whole = dir / "whole.mcap";
  const Written w = write_sample(whole, Compression::kZstd, 8192);
  const std::string bytes = read_all(whole);
  std::size_t previous = 0;
  for (double fraction : {0.05, 0.3, 0.5, 0.77, 0.95, 0.999}) {
    const fs::path cut = dir / "cut.mcap";
    write_all(cut, bytes.substr(0, static_cast<std::size_t>(static_cast<double>(bytes.size()) * fraction)));
    McapReader r(cut);
    const std::vector<McapMessage> got = read_messages(r);
    EXPECT_FALSE(r.closed()) << fraction;
    EXPECT_NE(r.damage().find("not closed"), std::string::npos) << r.damage();
    ASSERT_LE(got.size(), w.messages.size());
    for (std::size_t i = 0; i < got.size(); ++i) expect_same(got[i], w.messages[i]);
    EXPECT_GE(got.size(), previous) << "a longer prefix gives no fewer messages";
    previous = got.size();
  }
  EXPECT_GT(previous, 500u) << "a cut in the summary keeps every message";
}

TEST(Mcap, ADamagedChunkStopsTheReaderThereWithTheMessagesBeforeIt) {
  Scratch dir;
  const fs::path p = dir / "sample.mcap";
  const Written w = write_sample(p, Compression::kNone, 8192);
  std::string bytes = read_all(p);
  bytes[bytes.size() / 2] ^= 0x40;  // inside a chunk's records: its CRC no longer matches
  write_all(p, bytes);
  McapReader r(p);
  const std::vector<McapMessage> got = read_messages(r);
  EXPECT_FALSE(r.closed());
  EXPECT_NE(r.damage().find("byte "), std::string::npos) << r.damage();
  EXPECT_GT(got.size(), 100u);
  EXPECT_LT(got.size(), 600u);
  for (std::size_t i = 0; i < got.size(); ++i) expect_same(got[i], w.messages[i]);
}

TEST(Mcap, WhatIsNotMcapIsAnErrorNamingTheFile) {
  Scratch dir;
  const fs::path p = dir / "text.mcap";
  write_all(p, "hello, this is not a bag\n");
  try {
    McapReader r(p);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("text.mcap"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not an MCAP file"), std::string::npos);
  }
  write_all(p, "");
  EXPECT_THROW(McapReader{p}, InputError);
  EXPECT_THROW(McapReader{dir / "absent.mcap"}, InputError);
}

TEST(Mcap, AnEmptyClosedFileHasNoMessages) {
  Scratch dir;
  const fs::path p = dir / "empty.mcap";
  McapWriter(p).close();
  McapReader r(p);
  EXPECT_FALSE(r.next().has_value());
  EXPECT_TRUE(r.closed());
  EXPECT_EQ(r.damage(), "");
}

}  // namespace
}  // namespace stylecast::bag
