// BVH parse and format throughput on the Bandai-Namco takes (../shared/data/bandai2, or
// $STYLECAST_DATA/bandai2). Files are loaded into memory first: only bvh::parse and
// bvh::format are timed, single thread. Bytes processed = BVH text bytes.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "stylecast/bvh/bvh.hpp"

namespace {

std::filesystem::path data_dir() {
  if (const char* env = std::getenv("STYLECAST_DATA")) return env;
  return STYLECAST_DATA_DIR;
}

struct Corpus {
  std::vector<std::string> names;
  std::vector<std::string> texts;
  std::size_t bytes = 0;
};

std::string read_all(const std::filesystem::path& path) {
  std::string text;
  if (std::FILE* f = std::fopen(path.string().c_str(), "rb")) {
    char buffer[1 << 16];
    std::size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
    std::fclose(f);
  }
  return text;
}

const Corpus& corpus() {
  static const Corpus loaded = [] {
    Corpus c;
    const auto dir = data_dir() / "bandai2";
    std::vector<std::filesystem::path> paths;
    if (std::filesystem::is_directory(dir))
      for (const auto& entry : std::filesystem::directory_iterator(dir))
        if (entry.path().extension() == ".bvh") paths.push_back(entry.path());
    std::sort(paths.begin(), paths.end());
    for (const auto& path : paths) {
      c.names.push_back(path.string());
      c.texts.push_back(read_all(path));
      c.bytes += c.texts.back().size();
    }
    return c;
  }();
  return loaded;
}

void BM_BvhParse(benchmark::State& state) {
  const Corpus& c = corpus();
  if (c.texts.empty()) {
    state.SkipWithError(("no BVH files in " + (data_dir() / "bandai2").string()).c_str());
    return;
  }
  for (auto _ : state) {
    for (std::size_t i = 0; i < c.texts.size(); ++i) {
      stylecast::bvh::Motion motion = stylecast::bvh::parse(c.texts[i], c.names[i]);
      benchmark::DoNotOptimize(motion.channels.data());
    }
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(c.bytes));
  state.counters["files"] = static_cast<double>(c.texts.size());
  state.counters["corpus_MB"] = static_cast<double>(c.bytes) / 1e6;
}
BENCHMARK(BM_BvhParse)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_BvhFormat(benchmark::State& state) {
  const Corpus& c = corpus();
  if (c.texts.empty()) {
    state.SkipWithError(("no BVH files in " + (data_dir() / "bandai2").string()).c_str());
    return;
  }
  std::vector<stylecast::bvh::Motion> motions;
  motions.reserve(c.texts.size());
  for (std::size_t i = 0; i < c.texts.size(); ++i) motions.push_back(stylecast::bvh::parse(c.texts[i], c.names[i]));
  std::size_t written = 0;
  for (auto _ : state) {
    written = 0;
    for (const auto& motion : motions) {
      const std::string text = stylecast::bvh::format(motion);
      written += text.size();
      benchmark::DoNotOptimize(text.data());
    }
  }
  // Throughput in bytes written (shortest round-trip text, close to the input's size).
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(written));
  state.counters["written_MB"] = static_cast<double>(written) / 1e6;
}
BENCHMARK(BM_BvhFormat)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
