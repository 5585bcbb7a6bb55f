// Byte-identical files: the public H3.6M release repeats some takes under two subjects,
// which silently leaks test clips into training (PROTOCOLS.md §1.5).
#include <algorithm>
#include <map>
#include <tuple>

#include "stylecast/common/error.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/data/pose_text.hpp"

namespace stylecast::data {

std::vector<std::vector<std::filesystem::path>> find_identical_files(const std::vector<std::filesystem::path>& files) {
  // Sizes first: almost every file has a size of its own and is never read.
  std::map<std::uintmax_t, std::vector<std::filesystem::path>> by_size;
  for (const auto& path : files) {
    std::error_code ec;
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec) throw InputError(path.string(), "cannot read size: " + ec.message());
    by_size[size].push_back(path);
  }
  std::vector<std::vector<std::filesystem::path>> groups;
  for (auto& [size, candidates] : by_size) {
    if (candidates.size() < 2) continue;
    // Within one size: group by hash, then confirm byte equality against each group's first.
    std::map<std::uint64_t, std::vector<std::pair<std::filesystem::path, std::string>>> by_hash;
    for (const auto& path : candidates) {
      std::string bytes = read_file_bytes(path);
      const std::uint64_t hash = fnv1a64(bytes);
      by_hash[hash].emplace_back(path, std::move(bytes));
    }
    for (auto& [hash, entries] : by_hash) {
      std::vector<bool> used(entries.size(), false);
      for (std::size_t i = 0; i < entries.size(); ++i) {
        if (used[i]) continue;
        std::vector<std::filesystem::path> group{entries[i].first};
        for (std::size_t j = i + 1; j < entries.size(); ++j)
          if (!used[j] && entries[j].second == entries[i].second) {
            used[j] = true;
            group.push_back(entries[j].first);
          }
        if (group.size() > 1) {
          std::sort(group.begin(), group.end());
          groups.push_back(std::move(group));
        }
      }
    }
  }
  std::sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) { return a.front() < b.front(); });
  return groups;
}

std::vector<std::vector<H36mTake>> find_h36m_duplicates(const std::filesystem::path& h36m_dir,
                                                        const std::vector<int>& subjects) {
  const std::filesystem::path dir = resolve_h36m_dir(h36m_dir);
  std::vector<std::filesystem::path> files;
  std::map<std::filesystem::path, H36mTake> take_of;
  for (int subject : subjects.empty() ? h36m_all_subjects() : subjects)
    for (const std::string& action : h36m_actions())
      for (int subaction : {1, 2}) {
        H36mTake take{subject, action, subaction};
        std::filesystem::path path = h36m_file(dir, take);
        std::error_code ec;
        if (!std::filesystem::is_regular_file(path, ec)) continue;
        take_of.emplace(path, std::move(take));
        files.push_back(std::move(path));
      }
  std::vector<std::vector<H36mTake>> groups;
  for (const auto& group : find_identical_files(files)) {
    std::vector<H36mTake> takes;
    for (const auto& path : group) takes.push_back(take_of.at(path));
    // Subject order (S5 before S8) reads better than path order (S11 before S5).
    std::sort(takes.begin(), takes.end(), [](const H36mTake& a, const H36mTake& b) {
      return std::tie(a.subject, a.action, a.subaction) < std::tie(b.subject, b.action, b.subaction);
    });
    groups.push_back(std::move(takes));
  }
  std::sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) {
    return std::tie(a.front().subject, a.front().action, a.front().subaction) <
           std::tie(b.front().subject, b.front().action, b.front().subaction);
  });
  return groups;
}

}  // namespace stylecast::data
