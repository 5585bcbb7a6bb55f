#pragma once
// The 3-D scene of `stylecast view`: every subject's observed skeleton, its predicted window as
// ghosts, and a label with its style and live scores, as foxglove.SceneUpdate messages (the
// schema Foxglove's 3D panel draws with no plugin; msgs/foxglove, generated from npm's
// @foxglove/schemas). The page the view serves draws the same messages.
//
// World frame: metres, Z up (Foxglove's and ROS's convention), whatever the skeleton's unit and
// up axis (a Y-up skeleton is turned +90 degrees about X: (x, y, z) -> (x, -z, y)).
//
// Entities, per subject S (a SceneUpdate carries only those the message changed; an entity
// replaces the one of the same id, and goes after `lifetime` without an update):
//   S/observed   one LINE_LIST of the bones of the newest real frame
//   S/predicted  one LINE_LIST per ghost: frames spread over the newest window, the last one
//                included, fading with the horizon
//   S/label      text above the head: subject, style, MPJPE at the scored horizons beside the
//                zero-velocity guess (eval::LiveScorer, rolling)
// Each carries metadata (subject, kind, style; the label also the horizons' figures) for
// Foxglove's entity inspector and for scripts.
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "foxglove/SceneUpdate.pb.h"
#include "stylecast/eval/live_score.hpp"
#include "stylecast/live/subject_streams.hpp"
#include "stylecast/transport/codec.hpp"

namespace stylecast::view {

/// The Foxglove channel of the scene (not a stylecast bus topic: no kind/name).
inline constexpr const char* kSceneTopic = "/stylecast/scene";

struct SceneOptions {
  std::string frame_id = "stylecast";  ///< Foxglove frame of every entity
  int ghost_frames = 3;                ///< predicted frames drawn per window (>= 1)
  std::chrono::milliseconds lifetime{2000};
  /// How often a subject's label gets new scores (the label moves with every frame).
  std::chrono::milliseconds score_period{1000};
  eval::LiveScoreOptions scores;
  /// Subjects followed at most; messages of further ones are ignored and counted (a flood of
  /// subject ids costs bounded memory).
  std::size_t max_subjects = 256;
};

class SceneBuilder {
 public:
  explicit SceneBuilder(SceneOptions options = {});

  /// One decoded bus message, received at `now` (steady, for the rolling scores) and
  /// `receive_time_ns` (Unix time, the entities' timestamp). nullopt: nothing to draw changed
  /// (a skeleton, a style, a status, a frame before its skeleton).
  std::optional<foxglove::SceneUpdate> add(const transport::Envelope& envelope, std::chrono::steady_clock::time_point now,
                                           std::uint64_t receive_time_ns);

  const live::SubjectStreams& streams() const { return streams_; }
  /// Messages ignored because max_subjects were already followed.
  std::uint64_t ignored_subjects() const { return streams_.ignored(); }

 private:
  struct Subject {
    std::string style;
    std::string score_text;  ///< "200 ms 41 mm (zero-velocity 77)" ...
    std::vector<std::pair<std::string, std::string>> score_metadata;
    std::chrono::steady_clock::time_point scores_at{};
  };

  void refresh_scores(std::chrono::steady_clock::time_point now);

  SceneOptions options_;
  live::SubjectStreams streams_;
  eval::LiveScorer scorer_;
  std::map<std::string, Subject> subjects_;
  std::chrono::steady_clock::time_point scores_at_{};
};

}  // namespace stylecast::view
