// Writes one encoded instance of every stylecast message type to a file, for decoders in other
// languages (python_decode.py). Record format, all integers little-endian uint32:
//   frame_count, then per frame: byte_count, bytes
// Usage: transport_sample_writer <out-file> [BAG-DIR]
// With BAG-DIR it also writes the messages as MCAP bags there (samples-none.mcap,
// samples-zstd.mcap): the seeds of fuzz_bag.
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "stylecast/bag/bag.hpp"
#include "stylecast/transport/codec.hpp"
#include "transport_samples.hpp"

namespace {

void write_u32(std::ostream& out, std::uint32_t value) {
  const unsigned char bytes[4] = {static_cast<unsigned char>(value), static_cast<unsigned char>(value >> 8),
                                  static_cast<unsigned char>(value >> 16), static_cast<unsigned char>(value >> 24)};
  out.write(reinterpret_cast<const char*>(bytes), 4);
}

void write_record(std::ostream& out, const stylecast::transport::Multipart& frames) {
  write_u32(out, static_cast<std::uint32_t>(frames.size()));
  for (const std::string& frame : frames) {
    write_u32(out, static_cast<std::uint32_t>(frame.size()));
    out.write(frame.data(), static_cast<std::streamsize>(frame.size()));
  }
}

}  // namespace

int main(int argc, char** argv) {
  namespace t = stylecast::transport;
  namespace s = stylecast::test;
  if (argc != 2 && argc != 3) {
    std::cerr << "usage: transport_sample_writer <out-file> [BAG-DIR]\n"
                 "Writes one encoded message of every stylecast type (see tests/integration/python_decode.py).\n";
    return 2;
  }
  std::ofstream out(argv[1], std::ios::binary);
  if (!out) {
    std::cerr << argv[1] << ": cannot open for writing\n";
    return 1;
  }
  const std::vector<t::Multipart> records = {
      t::encode(t::skeleton_topic(s::kSampleSubject), s::sample_skeleton_msg()),
      t::encode(t::pose_topic(s::kSampleSubject), s::sample_pose_msg()),
      t::encode(t::style_topic(s::kSampleSubject), s::sample_style_demo_clip()),
      t::encode(t::style_topic(s::kSampleSubject), s::sample_style_demo_preset()),
      t::encode(t::style_topic(s::kSampleSubject), s::sample_style_demo_clear()),
      t::encode(t::prediction_topic(s::kSampleSubject), s::sample_window_msg()),
      t::encode(t::status_topic("node-1"), s::sample_status_msg()),
  };
  for (const t::Multipart& frames : records) {
    if (const auto decoded = t::decode(frames); !decoded) {
      std::cerr << "sample does not decode in C++: " << decoded.error().message << "\n";
      return 1;
    }
    write_record(out, frames);
  }
  out.close();
  if (!out) {
    std::cerr << argv[1] << ": write failed\n";
    return 1;
  }
  std::cout << "wrote " << records.size() << " messages to " << argv[1] << "\n";
  if (argc == 3) {
    namespace b = stylecast::bag;
    for (const auto compression : {b::Compression::kNone, b::Compression::kZstd}) {
      b::McapWriterOptions options;
      options.compression = compression;
      options.chunk_bytes = 2048;  // several chunks
      const std::string name = std::string(argv[2]) + "/samples-" +
                               (compression == b::Compression::kNone ? "none" : "zstd") + ".mcap";
      b::BagWriter bag(name, options);
      std::uint64_t t = 1'704'067'200'000'000'000ull;
      for (const t::Multipart& frames : records) bag.record(frames, t += 33'333'333);
      bag.close();
      std::cout << "wrote " << name << "\n";
    }
  }
  return 0;
}
