#pragma once
// The pose-vector text format of the Human3.6M exponential-map release: one frame a line,
// the values of the canonical pose vector (kinematics/pose_vector.hpp) separated by commas.
//
//   0.0000000,0.0000000,0.0000000,-0.0000001,...,0.4815416\n
//
// Reading tolerates CRLF line ends, spaces or tabs around values, one trailing comma per
// line and trailing blank lines. Everything else malformed throws stylecast::InputError
// naming the source and the 1-based line: a bad number, a line whose value count differs
// from the first line's ("expected 99 values, got 98"), a non-finite value, a blank line
// between frames, an input without frames.
//
// The format carries no frame rate and no skeleton: the caller knows them (50 fps for
// H3.6M files, see data/h36m.hpp).
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::data {

/// Parses pose text; `source` names the input in error messages (usually the file path).
/// @param expected_values values per line; 0 takes the count of the first line.
/// @throws InputError on malformed input (see the file comment).
kinematics::PoseSequence parse_pose_text(std::string_view text, const std::string& source,
                                         std::size_t expected_values = 0);

/// Reads and parses a file; errors name the path.
/// @throws InputError when the file cannot be read or is malformed.
kinematics::PoseSequence read_pose_text(const std::filesystem::path& path, std::size_t expected_values = 0);

/// Canonical text: shortest round-trip decimal form of every value (std::to_chars), so
/// parse_pose_text(format_pose_text(p)) == p exactly. Lines end in '\n'.
std::string format_pose_text(const kinematics::PoseSequence& poses);

/// Writes format_pose_text(poses) to `path`.
/// @throws InputError (naming the path) when the file cannot be written.
void write_pose_text(const std::filesystem::path& path, const kinematics::PoseSequence& poses);

/// The whole content of a file as bytes (no iostreams, one read).
/// @throws InputError naming the path when it cannot be opened or read.
std::string read_file_bytes(const std::filesystem::path& path);

}  // namespace stylecast::data
