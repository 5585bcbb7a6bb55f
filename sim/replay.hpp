#pragma once
// What the simulator replays: takes (BVH files, H3.6M exponential-map text files), playlists
// of takes, and one subject's stream over its playlist, paced by FramePacer.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pacing.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/transport/convert.hpp"

namespace stylecast::sim {

/// How the H3.6M text files are read: at the benchmark's 25 fps (even frames) or as stored (50).
struct ClipOptions {
  int h36m_fps = 25;
  /// What BVH files do not say, sent in their Skeleton message: the up axis (1: Y, 2: Z) and
  /// the length unit ("mm", "cm", "m", "in"). A node on another skeleton retargets by them.
  int bvh_up_axis = 1;
  std::string bvh_length_unit = "cm";
};

/// A loaded take with what the stream needs of it, computed once.
struct LoadedTake {
  std::string source;  ///< the path, for messages
  kinematics::PoseClip clip;
  transport::PoseLayout layout;
};

/// Reads a take: `.bvh` with the BVH reader, `.txt` as H3.6M exponential maps (99 values a
/// line) with data::h36m_skeleton(). Throws InputError naming the file (and line) when it is
/// absent, of an unknown kind or malformed, and when it has no frames.
std::shared_ptr<const LoadedTake> load_take_file(const std::filesystem::path& path, const ClipOptions& options);

/// Frames [from, to) of a clip (to = -1: the end). Throws InputError naming `source` when
/// the range is empty or outside the clip's frames.
kinematics::PoseClip slice_clip(const kinematics::PoseClip& clip, int from, int to, const std::string& source);

/// A subject name from a file or directory name: characters outside [A-Za-z0-9_.-] become
/// '_', at most 64 characters (transport::is_valid_name holds for the result).
std::string subject_name_from_path(const std::filesystem::path& path);

/// `name`, or name-2, name-3, ... when `taken` already has it.
std::string unique_subject_name(const std::string& name, const std::vector<std::string>& taken);

/// The takes a subject plays one after another: one file, or every *.bvh of a directory in
/// file-name order (data::list_takes). Throws InputError naming the path when it does not
/// exist or a directory has no BVH takes.
std::vector<std::filesystem::path> playlist_for(const std::filesystem::path& file_or_directory);

/// One subject of the simulation, as configured.
struct SubjectConfig {
  std::string name;
  std::filesystem::path source;  ///< a take file, or a directory of BVH takes (playlist_for)
  bool loop = false;             ///< after the last take, start again
  int start_frame = 0;           ///< of the first take, once
  ClipOptions clip_options;
  /// Where it was configured ("scenario.yaml:3"; empty on the command line): errors
  /// about the subject's files are prefixed with it.
  std::string origin;
};

/// A subject's stream: frame n of the stream is at deadline(n) and shows the playlist's
/// pose start_frame + n (the pose under the wall clock: a pause skips frames of the motion,
/// not just of the stream). Loads takes as the stream reaches them and keeps the next one
/// ready. Stream frame indices count on across takes and loops.
class SubjectStream {
 public:
  /// Called when a take other than the first fails to load: the stream skips it.
  using TakeErrorHandler = std::function<void(const std::string& message)>;

  /// Lists the playlist and loads the first take (InputError as playlist_for and
  /// load_take_file, prefixed with config.origin; InputError when start_frame is not a frame
  /// of it). Frame 0 is due at `origin`.
  SubjectStream(SubjectConfig config, SteadyClock::time_point origin, double rate, TakeErrorHandler on_take_error = {});

  /// Restarts the stream's clock: frame 0 is due at `origin`. For a stream built before the
  /// replay starts (inputs are checked first). @pre next_frame() == 0
  void start_clock(SteadyClock::time_point origin);

  const std::string& name() const { return config_.name; }
  const SubjectConfig& config() const { return config_; }
  bool finished() const { return finished_; }

  /// Index and deadline of the next frame. @pre !finished()
  std::uint64_t next_frame() const { return next_frame_; }
  SteadyClock::time_point next_deadline() const { return pacer_.deadline(next_frame_); }

  /// The take and row of the next frame. @pre !finished()
  const LoadedTake& current_take() const { return *take_; }
  int current_row() const { return row_; }
  /// 0-based position of the current take in the playlist, and the playlist.
  std::size_t current_take_index() const { return take_index_; }
  const std::vector<std::filesystem::path>& takes() const { return takes_; }

  /// Moves past the next frame (takes the following take, loops or finishes as configured).
  void advance();

  /// Skips every frame due before `time` (a freeze of the rig); returns how many.
  std::uint64_t skip_until(SteadyClock::time_point time);

  /// The wall-clock frame position (FramePacer::frame_position) at `time`.
  double frame_position(SteadyClock::time_point time) const { return pacer_.frame_position(time); }

  /// Takes started so far (the first included; a loop over one file counts each pass).
  std::uint64_t takes_started() const { return takes_started_; }
  /// Takes of the playlist that could not be loaded and were skipped.
  std::uint64_t takes_skipped() const { return takes_skipped_; }

 private:
  std::shared_ptr<const LoadedTake> load_or_skip(std::size_t index);
  void start_take(std::size_t index, std::shared_ptr<const LoadedTake> take);

  SubjectConfig config_;
  TakeErrorHandler on_take_error_;
  std::vector<std::filesystem::path> takes_;
  std::shared_ptr<const LoadedTake> take_;  // before pacer_: its initialiser loads the first take
  FramePacer pacer_;
  std::size_t take_index_ = 0;
  std::shared_ptr<const LoadedTake> next_take_;  // prefetched take_index_ + 1 (wrapping)
  std::size_t next_take_index_ = 0;
  int row_ = 0;
  std::uint64_t next_frame_ = 0;
  bool finished_ = false;
  std::uint64_t takes_started_ = 0;
  std::uint64_t takes_skipped_ = 0;
};

}  // namespace stylecast::sim
