#pragma once
// Shared by the libFuzzer targets of tests/fuzz (docs/reliability.md).
//
// A target calls the reader under test and lets through only the failure its contract names
// (InputError for the file readers; nothing at all for the codec). Anything else is a bug:
// contract_broken() prints it and aborts, which libFuzzer reports as a crash with the
// input saved for reproduction. ASan and UBSan report memory errors and undefined
// behaviour themselves.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>

namespace stylecast::fuzz {

[[noreturn]] inline void contract_broken(std::string_view target, std::string_view what) {
  std::fprintf(stderr, "\n%.*s: contract broken: %.*s\n", static_cast<int>(target.size()), target.data(),
               static_cast<int>(what.size()), what.data());
  std::abort();
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A private folder for the files a reader needs on disk (config files, model directories),
/// one per process (libFuzzer's -jobs/-fork run several), removed at exit.
class ScratchDir {
 public:
  static const std::filesystem::path& get() {
    static ScratchDir dir;
    return dir.path_;
  }

 private:
  ScratchDir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/stylecast-fuzz-XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) contract_broken("fuzz", "cannot create a scratch directory in $TMPDIR");
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::filesystem::path path_;
};

/// Writes the fuzz input to `path` (whole file, binary).
inline void write_file(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) contract_broken("fuzz", "cannot write " + path.string());
}

}  // namespace stylecast::fuzz
