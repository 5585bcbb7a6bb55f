#include "stylecast/common/atomic_file.hpp"

#include <fstream>
#include <system_error>

#include "stylecast/common/error.hpp"

namespace stylecast {

void write_file_atomically(const std::filesystem::path& path, const std::string& content) {
  const std::filesystem::path temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(temporary.string(), "cannot write");
    out << content;
    if (!out.flush()) throw InputError(temporary.string(), "write failed");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) throw InputError(path.string(), "cannot rename " + temporary.string() + " to it: " + ec.message());
}

}  // namespace stylecast
