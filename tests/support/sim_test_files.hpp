#pragma once
// Small take files for the simulator's unit tests, written to a temporary directory.
#include <filesystem>
#include <fstream>
#include <string>

#include "process_files.hpp"

namespace stylecast::sim::test {

using stylecast::test::TempDir;

inline void write_text(const std::filesystem::path& path, const std::string& text) { std::ofstream(path) << text; }

/// A two-joint BVH take: `frames` frames, the root's X position = the frame number (so a
/// test can read which frame of the file it got), `frame_time_s` apart. `bone` changes the
/// skeleton (its child offset).
inline std::string tiny_bvh(int frames, double frame_time_s = 0.1, double bone = 10.0) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
      "Yrotation\n\tJOINT Head\n\t{\n\t\tOFFSET 0 " +
      std::to_string(bone) +
      " 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames: " +
      std::to_string(frames) + "\nFrame Time: " + std::to_string(frame_time_s) + "\n";
  for (int f = 0; f < frames; ++f) text += std::to_string(f) + " 0 0 0 0 0 0 0 0\n";
  return text;
}

}  // namespace stylecast::sim::test
