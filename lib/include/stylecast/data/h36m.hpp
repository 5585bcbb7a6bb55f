#pragma once
// Human3.6M in the exponential-map release of Martinez et al. 2017 (see
// ../shared/data/h36m/README.md): files `S<subject>/<action>_<subaction>.txt`, 50 fps, 99
// values a frame in the canonical pose layout (kinematics/pose_vector.hpp, J = 32):
// global translation (mm), then 32 exponential maps (radians), the first the global rotation.
//
// What this header provides:
//   - the dataset's vocabulary (actions, train/test subjects) and skeleton;
//   - loading takes, even frames only (25 fps) by default, with missing files reported
//     together instead of failing on the first;
//   - detection of byte-identical files across subjects (the public release has some: the
//     S5 test clips of smoking and posing also appear as S8 and S6 training clips);
//   - the SRNN test windows of PROTOCOLS.md §1, with numpy's legacy RandomState
//     reproduced bit for bit so that the windows are those of every published table.
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::data {

// ---------------------------------------------------------------------------------------
// Vocabulary

inline constexpr int kH36mJointCount = 32;
inline constexpr int kH36mPoseDim = kinematics::pose_dim(kH36mJointCount);  // 99
inline constexpr double kH36mFileFrameTimeS = 1.0 / 50.0;  // as stored
inline constexpr double kH36mFrameTimeS = 1.0 / 25.0;      // after keep_even_frames
inline constexpr int kH36mTestSubject = 5;

/// The 15 actions in the column order of the published tables (Martinez et al. 2017):
/// walking eating smoking discussion directions greeting phoning posing purchases sitting
/// sittingdown takingphoto waiting walkingdog walkingtogether.
const std::vector<std::string>& h36m_actions();
/// Training subjects of the standard protocol: {1, 6, 7, 8, 9, 11}.
const std::vector<int>& h36m_train_subjects();
/// Every subject of the release: {1, 5, 6, 7, 8, 9, 11}.
const std::vector<int>& h36m_all_subjects();
/// True for one of h36m_actions().
bool is_h36m_action(const std::string& action);

/// The 32-joint H3.6M skeleton: parents and bone offsets (mm, in the parent's frame) as
/// in the forward-kinematics code accompanying Martinez et al. 2017. Joint 0 (Hips) is the
/// root and translation joint; Y is up (the legs hang along -Y); joint 1.. are the right
/// leg, 6.. the left leg, 11.. spine and head, 16.. the left arm, 24.. the right arm.
/// Zero-length "Site" joints are kept so that the pose vector has its 99 values.
/// rotation_orders are ZXY (only used when exporting to BVH).
kinematics::Skeleton h36m_skeleton();

/// The files' rotations are transposed with respect to the canonical layout: the code
/// that defines them (Martinez et al.'s forward kinematics) multiplies row vectors, so a
/// stored exponential map r is the local rotation expmap(-r) = expmap(r)^T in our
/// convention (v_parent = R v_child). Forward kinematics, heading and BVH export need the
/// canonical form (with raw values the knees of S5 walking bend backwards); the Euler-angle
/// benchmark is defined on the raw values. Negates values 3..98; its own inverse.
/// @pre poses.cols() == 99.
kinematics::PoseSequence h36m_to_canonical(const kinematics::PoseSequence& h36m_poses);
/// The inverse of h36m_to_canonical (the same operation).
kinematics::PoseSequence h36m_from_canonical(const kinematics::PoseSequence& canonical_poses);

// ---------------------------------------------------------------------------------------
// Files and loading

/// One recording: subject, action, subaction (1 or 2).
struct H36mTake {
  int subject = 0;
  std::string action;
  int subaction = 1;

  /// "S5/walking_1", the notation of the data README.
  std::string name() const;
  bool operator==(const H36mTake& other) const {
    return subject == other.subject && action == other.action && subaction == other.subaction;
  }
  bool operator!=(const H36mTake& other) const { return !(*this == other); }
};

/// The folder holding S1, S5, ...: `dir` itself when it has S<n> folders, otherwise
/// `dir`/h36m when that exists (so both the data root and the h36m folder are accepted).
/// @throws InputError naming `dir` when neither holds H3.6M subject folders.
std::filesystem::path resolve_h36m_dir(const std::filesystem::path& dir);

/// `h36m_dir`/S<subject>/<action>_<subaction>.txt (no check that it exists).
std::filesystem::path h36m_file(const std::filesystem::path& h36m_dir, const H36mTake& take);

/// Rows 0, 2, 4, ... : the 50 fps files become the protocol's 25 fps.
kinematics::PoseSequence keep_even_frames(const kinematics::PoseSequence& poses);

/// A loaded take. poses: frames x 99, the file's raw values (see h36m_to_canonical), 25 fps
/// when even frames were kept (frame_time_s).
struct H36mSequence {
  H36mTake take;
  double frame_time_s = kH36mFrameTimeS;
  kinematics::PoseSequence poses;
};

/// Reads one take. @throws InputError naming the file when it is absent or malformed.
H36mSequence load_h36m_take(const std::filesystem::path& h36m_dir, const H36mTake& take, bool even_frames = true);

/// Which takes to load. Empty `actions` means all 15.
struct H36mSelection {
  std::vector<int> subjects;
  std::vector<std::string> actions;
  std::vector<int> subactions = {1, 2};
};

struct H36mLoadOptions {
  bool even_frames = true;
  /// false: absent files are an error (one InputError listing all of them, thrown before
  /// anything is read); true: they are skipped and listed in H36mLoadReport::missing.
  bool skip_missing = true;
  /// Drop every selected take whose file is byte-identical to a file of one of these
  /// subjects (outside the selection's own subjects), e.g. {5} for a leak-free training set.
  std::vector<int> drop_duplicates_of_subjects;
};

struct H36mDroppedDuplicate {
  H36mTake dropped;    // the selected take that was not loaded
  H36mTake identical;  // the take (of a subject in drop_duplicates_of_subjects) it equals
};

struct H36mLoadReport {
  std::vector<H36mSequence> sequences;  // in selection order: subject, action, subaction
  std::vector<H36mTake> missing;        // absent files that were skipped
  std::vector<H36mDroppedDuplicate> dropped_duplicates;

  /// One line for logs and tables, e.g. "loaded 170 takes; missing (skipped): S7/smoking_1 ...;
  /// dropped as identical to test files: S8/smoking_1 (= S5/smoking_1) ...".
  std::string summary() const;
};

/// Loads a selection of takes. @throws InputError for unknown actions, a missing
/// h36m_dir, malformed files, and (when !skip_missing) absent files, all named in one message.
H36mLoadReport load_h36m(const std::filesystem::path& h36m_dir, const H36mSelection& selection,
                         const H36mLoadOptions& options = {});

/// The standard training set: subjects h36m_train_subjects(), the given actions (empty:
/// all), even frames, absent files skipped and reported, and (leak_free) every file
/// byte-identical to an S5 file dropped and reported (PROTOCOLS.md §1.5).
H36mLoadReport load_h36m_train(const std::filesystem::path& h36m_dir, const std::vector<std::string>& actions = {},
                               bool leak_free = true);

/// The S5 test takes of the given actions (empty: all), even frames, absent files skipped
/// and reported.
H36mLoadReport load_h36m_test(const std::filesystem::path& h36m_dir, const std::vector<std::string>& actions = {});

// ---------------------------------------------------------------------------------------
// Byte-identical files

/// Groups of byte-identical files (each group has two or more paths, sorted; groups sorted
/// by their first path). Files are compared by size, then a 64-bit content hash, then
/// byte by byte, so a hash collision cannot join two different files.
/// @throws InputError naming a file that cannot be read.
std::vector<std::vector<std::filesystem::path>> find_identical_files(const std::vector<std::filesystem::path>& files);

/// Groups of byte-identical takes among the existing files of `subjects` (empty: all seven
/// subjects) and all actions and subactions. For this copy of the data the groups include
/// {S5/smoking_1, S8/smoking_1} and {S5/posing_1, S6/posing_1}.
std::vector<std::vector<H36mTake>> find_h36m_duplicates(const std::filesystem::path& h36m_dir,
                                                        const std::vector<int>& subjects = {});

// ---------------------------------------------------------------------------------------
// SRNN test windows (PROTOCOLS.md §1.2)

/// The subset of numpy's legacy `numpy.random.RandomState` that the protocol uses: MT19937
/// seeded with init_genrand(seed) (as std::mt19937 is), `randint` by masked rejection on
/// 32-bit draws. Bit-compatible with numpy for ranges below 2^32.
class LegacyRandomState {
 public:
  explicit LegacyRandomState(std::uint32_t seed) : engine_(seed) {}

  /// numpy's next_uint32: the next raw MT19937 output.
  std::uint32_t next_uint32() { return static_cast<std::uint32_t>(engine_()); }

  /// numpy's `randint(low, high)`: uniform in [low, high). Draws nothing when high - low
  /// == 1, exactly like numpy. @pre low < high and high - low <= 2^32.
  /// @throws std::invalid_argument when low >= high or the range is too large.
  std::int64_t randint(std::int64_t low, std::int64_t high);

 private:
  std::mt19937 engine_;
};

inline constexpr std::uint32_t kSrnnSeed = 1234567890;  // the 8 windows of every published table
/// Seed of the 256-window evaluation. PROTOCOLS.md asks for "another seed"; we use the SRNN
/// seed + 1 so that the 256 windows are not a superset of the 8. (LTD / History Repeats
/// Itself draw their 256 windows with 1234567890 and a different range: not comparable.)
inline constexpr std::uint32_t kSrnn256Seed = 1234567891;
inline constexpr int kSrnnWindowCount = 8;
inline constexpr int kSrnnHistoryFrames = 50;  // 2 s at 25 fps
inline constexpr int kSrnnFutureFrames = 25;   // 1 s at 25 fps

/// The protocol's seed for a window count: kSrnnSeed for 8, kSrnn256Seed for any other.
std::uint32_t srnn_seed_for(int window_count);

/// The seed indices: `count` draws alternating randint(16, T1 - 150), randint(16, T2 - 150)
/// (T1, T2: even-frame lengths of S5 subactions 1 and 2). For T1 = 1500, T2 = 1261 (S5
/// walking) and the defaults: 1087, 955, 1145, 332, 660, 304, 201, 54.
/// @throws std::invalid_argument when a take is too short (T <= 166) or count < 0.
std::vector<int> srnn_seed_indices(int T1, int T2, std::uint32_t seed = kSrnnSeed, int count = kSrnnWindowCount);

/// One test window. With k = seed index + 50: history = frames k-50 .. k-1, ground truth
/// = frames k .. k+24 of the subaction's even frames (raw values, 99 columns).
struct SrnnWindow {
  int subaction = 1;  // 1 for even window numbers, 2 for odd ones
  int first_future_frame = 0;  // k, in even-frame numbering
  kinematics::PoseSequence history;       // kSrnnHistoryFrames x 99
  kinematics::PoseSequence ground_truth;  // kSrnnFutureFrames x 99
};

/// Cuts the windows from the two S5 subactions (even frames, 25 fps).
std::vector<SrnnWindow> srnn_windows(const kinematics::PoseSequence& subaction1,
                                     const kinematics::PoseSequence& subaction2, std::uint32_t seed = kSrnnSeed,
                                     int count = kSrnnWindowCount);

/// Reads S5/<action>_1 and _2 and cuts the windows.
/// @throws InputError naming every absent file in one message, or a malformed file.
std::vector<SrnnWindow> load_srnn_windows(const std::filesystem::path& h36m_dir, const std::string& action,
                                          std::uint32_t seed = kSrnnSeed, int count = kSrnnWindowCount);

}  // namespace stylecast::data
