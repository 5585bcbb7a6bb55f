#pragma once
// Files another process polls for (the endpoint a wildcard port resolved to): written under a
// temporary name and renamed, so a reader sees nothing or the whole content.
#include <filesystem>
#include <string>

namespace stylecast {

/// Writes `content` to PATH.tmp, then renames it to `path`. Throws InputError naming the file.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

}  // namespace stylecast
