// libFuzzer target: the BVH reader (lib/src/bvh/parse.cpp) and what the tools do with a file
// it accepts. Input: BVH text. Contract (bvh.hpp): every malformed input throws InputError.
// For a file it accepts:
//   - forward kinematics of the first and last frame and the pose-vector conversion run;
//   - format() writes it and parse() reads that back to the same skeleton and channels
//     (the writer's output must always be readable, and numbers round-trip exactly).
#include <cstdint>
#include <stdexcept>
#include <string>

#include "fuzz_support.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"

namespace {

using stylecast::fuzz::contract_broken;
namespace bvh = stylecast::bvh;

void check_accepted(const bvh::Motion& motion) {
  try {
    if (motion.frame_count() > 0) {
      (void)bvh::joint_positions(motion, 0);
      (void)bvh::joint_positions(motion, motion.frame_count() - 1);
    }
    (void)bvh::to_pose_clip(motion);
  } catch (const std::exception& e) {
    contract_broken("fuzz_bvh", std::string("an accepted file fails downstream: ") + e.what());
  }
  std::string text;
  try {
    text = bvh::format(motion);
  } catch (const std::exception& e) {
    contract_broken("fuzz_bvh", std::string("format() of an accepted file throws: ") + e.what());
  }
  bvh::Motion again;
  try {
    again = bvh::parse(text, "formatted.bvh");
  } catch (const std::exception& e) {
    contract_broken("fuzz_bvh", std::string("format() output does not parse: ") + e.what());
  }
  if (again.skeleton.joint_names != motion.skeleton.joint_names || again.skeleton.parents != motion.skeleton.parents ||
      again.joint_channels != motion.joint_channels || again.skeleton.offsets != motion.skeleton.offsets ||
      again.frame_time_s != motion.frame_time_s || again.channels.rows() != motion.channels.rows() ||
      again.channels.cols() != motion.channels.cols() || again.channels != motion.channels)
    contract_broken("fuzz_bvh", "format() -> parse() changes the motion");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  bvh::Motion motion;
  try {
    motion = bvh::parse(stylecast::fuzz::as_text(data, size), "fuzz.bvh");
  } catch (const stylecast::InputError&) {
    return 0;  // rejected with a message naming the line: what the reader promises
  } catch (const std::exception& e) {
    contract_broken("fuzz_bvh", std::string("parse() threw a non-InputError: ") + e.what());
  }
  check_accepted(motion);
  return 0;
}
