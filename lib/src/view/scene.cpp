#include "stylecast/view/scene.hpp"

#include "stylecast/transport/topic.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <utility>

namespace stylecast::view {
namespace {

struct Rgba {
  double r, g, b, a;
};
constexpr Rgba kObserved{0.30, 0.55, 0.85, 1.0};   // blue: what the person did
constexpr Rgba kPredicted{0.95, 0.45, 0.15, 0.9};  // orange: what the node expects next
constexpr Rgba kLabel{0.95, 0.95, 0.95, 1.0};
constexpr double kBoneThickness = 0.025;  // m
constexpr double kLabelAboveHead = 0.25;  // m

void set_colour(foxglove::Color* c, const Rgba& rgba, double alpha_scale = 1.0) {
  c->set_r(rgba.r);
  c->set_g(rgba.g);
  c->set_b(rgba.b);
  c->set_a(rgba.a * alpha_scale);
}

std::string format(const char* f, double v) {
  char text[32];
  std::snprintf(text, sizeof text, f, v);
  return text;
}

}  // namespace

SceneBuilder::SceneBuilder(SceneOptions options)
    : options_(std::move(options)), streams_(options_.max_subjects), scorer_(options_.scores) {
  if (options_.ghost_frames < 1) throw std::invalid_argument("SceneOptions::ghost_frames must be at least 1");
}

void SceneBuilder::refresh_scores(std::chrono::steady_clock::time_point now) {
  if (now - scores_at_ < options_.score_period) return;
  scores_at_ = now;
  for (const eval::SubjectScore& s : scorer_.report(now)) {
    Subject& subject = subjects_[s.subject];
    subject.score_text.clear();
    subject.score_metadata.clear();
    for (const eval::HorizonScore& h : s.horizons) {
      if (!h.model_mm || h.frames == 0) continue;
      const std::string at = format("%.0f ms", h.actual_ms);
      subject.score_text += "\n" + at + ": " + format("%.0f", *h.model_mm) + " mm";
      if (h.zero_velocity_mm) subject.score_text += " (zero-velocity " + format("%.0f", *h.zero_velocity_mm) + ")";
      subject.score_metadata.emplace_back("mpjpe_mm@" + at, format("%.1f", *h.model_mm));
      if (h.zero_velocity_mm)
        subject.score_metadata.emplace_back("zero_velocity_mm@" + at, format("%.1f", *h.zero_velocity_mm));
    }
  }
}

std::optional<foxglove::SceneUpdate> SceneBuilder::add(const transport::Envelope& envelope,
                                                      std::chrono::steady_clock::time_point now,
                                                      std::uint64_t receive_time_ns) {
  live::StreamUpdate update = streams_.add(envelope);
  if (update.kind != live::StreamUpdate::Kind::kObserved && update.kind != live::StreamUpdate::Kind::kPredicted)
    return std::nullopt;
  const live::SubjectStream& stream = streams_.subjects().at(update.subject);
  const kinematics::Skeleton& skeleton = *stream.skeleton;
  Subject& subject = subjects_[update.subject];

  foxglove::SceneUpdate scene;
  auto entity = [&](const std::string& kind) {
    foxglove::SceneEntity* e = scene.add_entities();
    e->mutable_timestamp()->set_seconds(static_cast<std::int64_t>(receive_time_ns / 1000000000u));
    e->mutable_timestamp()->set_nanos(static_cast<std::int32_t>(receive_time_ns % 1000000000u));
    e->set_frame_id(options_.frame_id);
    e->set_id(update.subject + "/" + kind);
    const auto lifetime_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(options_.lifetime).count();
    e->mutable_lifetime()->set_seconds(lifetime_ns / 1000000000);
    e->mutable_lifetime()->set_nanos(static_cast<std::int32_t>(lifetime_ns % 1000000000));
    auto meta = [e](const std::string& key, const std::string& value) {
      foxglove::KeyValuePair* kv = e->add_metadata();
      kv->set_key(key);
      kv->set_value(value);
    };
    meta("subject", update.subject);
    meta("kind", kind);
    meta("style", subject.style);
    return std::make_pair(e, meta);
  };
  // The bones of one frame: joint -> parent, except the translation joint's link to a fixed
  // origin above it (Bandai-Namco's joint_Root), which is no bone of the person.
  auto bones = [&](foxglove::LinePrimitive* line, const kinematics::JointPositions& mm) {
    line->set_type(foxglove::LinePrimitive::LINE_LIST);
    line->set_thickness(kBoneThickness);
    line->mutable_pose()->mutable_orientation()->set_w(1.0);
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      const int p = skeleton.parents[j];
      if (p < 0 || j == skeleton.translation_joint) continue;
      for (int k : {p, j}) {
        const Eigen::Vector3d v = live::to_z_up_metres(mm.row(k).transpose(), skeleton.up_axis);
        foxglove::Point3* point = line->add_points();
        point->set_x(v.x());
        point->set_y(v.y());
        point->set_z(v.z());
      }
    }
  };

  if (update.kind == live::StreamUpdate::Kind::kPredicted) {
    subject.style = update.prediction.style;
    const auto& frames = update.prediction.positions_mm;
    const int m = static_cast<int>(frames.size());
    const int ghosts = std::min(options_.ghost_frames, m);
    auto [e, meta] = entity("predicted");
    meta("horizon_ms", format("%.0f", 1000.0 * m * update.prediction.frame_time_s));
    for (int g = 1; g <= ghosts; ++g) {
      const int k = (g * m) / ghosts - 1;  // spread over the window, the last frame included
      foxglove::LinePrimitive* line = e->add_lines();
      bones(line, frames[k]);
      const double fade = ghosts > 1 ? 0.6 * (g - 1) / (ghosts - 1) : 0.0;
      set_colour(line->mutable_color(), kPredicted, 1.0 - fade);
    }
    scorer_.add_prediction(update.subject, std::move(update.prediction), now);
  } else {
    auto [e, meta] = entity("observed");
    meta("frame_index", std::to_string(update.observed.frame_index));
    foxglove::LinePrimitive* line = e->add_lines();
    bones(line, update.observed.positions_mm);
    set_colour(line->mutable_color(), kObserved);

    // The label follows the head (the highest joint).
    Eigen::Vector3d top(0, 0, -1e300), sum = Eigen::Vector3d::Zero();
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      const Eigen::Vector3d v = live::to_z_up_metres(update.observed.positions_mm.row(j).transpose(), skeleton.up_axis);
      sum += v;
      top.z() = std::max(top.z(), v.z());
    }
    const Eigen::Vector3d centre = sum / skeleton.joint_count();
    scorer_.add_observed(update.subject, std::move(update.observed), now);
    refresh_scores(now);
    auto [label, label_meta] = entity("label");
    for (const auto& [key, value] : subject.score_metadata) label_meta(key, value);
    foxglove::TextPrimitive* text = label->add_texts();
    text->mutable_pose()->mutable_position()->set_x(centre.x());
    text->mutable_pose()->mutable_position()->set_y(centre.y());
    text->mutable_pose()->mutable_position()->set_z(top.z() + kLabelAboveHead);
    text->mutable_pose()->mutable_orientation()->set_w(1.0);
    text->set_billboard(true);
    text->set_scale_invariant(true);
    text->set_font_size(14);
    set_colour(text->mutable_color(), kLabel);
    text->set_text(update.subject + (subject.style.empty() ? "" : " · " + subject.style) + subject.score_text);
  }
  return scene;
}

}  // namespace stylecast::view
