#pragma once
// weights.pt (a libtorch archive: a ZIP file of pickles and raw tensor data) is checked here
// before libtorch reads it. libtorch's reader trusts the lengths inside the archive's pickles:
// a corrupt data.pkl made it reserve a 4 GB string (found by fuzz_model_weights), and its
// pickle reader cannot be instrumented. Every ZIP entry carries a CRC-32 of its content,
// which libtorch does not verify; a file whose structure or any entry's CRC is wrong is
// refused here, so that a truncated copy, a bit flip or a file that is not an archive is an
// InputError naming it, and libtorch only sees the bytes torch::save wrote. Private to lib/src.
#include <filesystem>

namespace stylecast::model {

/// Throws InputError(path, ...) when `path` is not a ZIP archive whose central directory,
/// local headers and entry contents (CRC-32, sizes; stored or deflated) are all consistent.
void check_weights_archive(const std::filesystem::path& path);

}  // namespace stylecast::model
