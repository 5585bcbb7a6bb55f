// The SRNN test windows (PROTOCOLS.md §1.2), reproduced bit for bit from numpy's legacy
// RandomState so that our windows are the published ones.
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"

namespace stylecast::data {
namespace {

constexpr int kSrnnLowIndex = 16;
// Martinez et al. leave room for the 50-frame history and 100 frames of future.
constexpr int kSrnnTailFrames = 150;

}  // namespace

std::int64_t LegacyRandomState::randint(std::int64_t low, std::int64_t high) {
  if (low >= high) throw std::invalid_argument("randint: low >= high");
  const std::uint64_t range = static_cast<std::uint64_t>(high) - static_cast<std::uint64_t>(low) - 1;
  if (range > 0xFFFFFFFFull) throw std::invalid_argument("randint: range needs 64-bit draws, not implemented");
  // numpy returns low without consuming a draw when the range is a single value.
  if (range == 0) return low;
  std::uint64_t mask = range;
  for (int shift = 1; shift < 64; shift <<= 1) mask |= mask >> shift;
  std::uint64_t v = 0;
  do {
    v = next_uint32() & mask;
  } while (v > range);
  return low + static_cast<std::int64_t>(v);
}

std::uint32_t srnn_seed_for(int window_count) {
  return window_count == kSrnnWindowCount ? kSrnnSeed : kSrnn256Seed;
}

std::vector<int> srnn_seed_indices(int T1, int T2, std::uint32_t seed, int count) {
  if (count < 0) throw std::invalid_argument("srnn_seed_indices: negative count");
  const int min_length = kSrnnLowIndex + kSrnnTailFrames + 1;
  if (T1 < min_length || T2 < min_length)
    throw std::invalid_argument("srnn_seed_indices: subactions need at least " + std::to_string(min_length) +
                                " even frames, got " + std::to_string(T1) + " and " + std::to_string(T2));
  LegacyRandomState rng(seed);
  std::vector<int> indices;
  indices.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const int T = (i % 2 == 0) ? T1 : T2;
    indices.push_back(static_cast<int>(rng.randint(kSrnnLowIndex, T - kSrnnTailFrames)));
  }
  return indices;
}

std::vector<SrnnWindow> srnn_windows(const kinematics::PoseSequence& subaction1,
                                     const kinematics::PoseSequence& subaction2, std::uint32_t seed, int count) {
  const std::vector<int> indices =
      srnn_seed_indices(static_cast<int>(subaction1.rows()), static_cast<int>(subaction2.rows()), seed, count);
  std::vector<SrnnWindow> windows;
  windows.reserve(indices.size());
  for (std::size_t i = 0; i < indices.size(); ++i) {
    const kinematics::PoseSequence& source = (i % 2 == 0) ? subaction1 : subaction2;
    SrnnWindow w;
    w.subaction = (i % 2 == 0) ? 1 : 2;
    w.first_future_frame = indices[i] + kSrnnHistoryFrames;
    w.history = source.middleRows(w.first_future_frame - kSrnnHistoryFrames, kSrnnHistoryFrames);
    w.ground_truth = source.middleRows(w.first_future_frame, kSrnnFutureFrames);
    windows.push_back(std::move(w));
  }
  return windows;
}

std::vector<SrnnWindow> load_srnn_windows(const std::filesystem::path& h36m_dir, const std::string& action,
                                          std::uint32_t seed, int count) {
  H36mSelection selection;
  selection.subjects = {kH36mTestSubject};
  selection.actions = {action};
  H36mLoadOptions options;
  options.skip_missing = false;  // both subactions are needed: name every absent one
  const H36mLoadReport report = load_h36m(h36m_dir, selection, options);
  return srnn_windows(report.sequences.at(0).poses, report.sequences.at(1).poses, seed, count);
}

}  // namespace stylecast::data
