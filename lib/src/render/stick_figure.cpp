// Stick figures of motions over time (render/stick_figure.hpp).
#include "stylecast/render/stick_figure.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "canvas.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::render {
namespace {

using detail::Canvas;

// Layout in pixels.
constexpr double kMarginPx = 16.0;
constexpr double kHeaderPx = 34.0;  // title and legend line
constexpr double kRowPadTopPx = 10.0;
constexpr double kRowPadBottomPx = 8.0;  // below the floor line
constexpr double kTimeLabelsPx = 22.0;
constexpr double kTitleFontPx = 17.0;
constexpr double kLabelFontPx = 13.0;
constexpr double kTimeFontPx = 11.5;
constexpr int kDefaultMaxColumns = 12;
constexpr double kPi = 3.14159265358979323846;

// Figure proportions in metres.
constexpr double kHeadRadiusM = 0.095;
constexpr double kTravelThresholdM = 0.1;  // root spread above which a motion "walks"

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }
bool ends_with(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}

double metres_per_unit(const std::string& unit) {
  if (unit == "mm") return 0.001;
  if (unit == "cm") return 0.01;
  return 1.0;
}

Rgb mix(Rgb a, Rgb b, double t) { return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t}; }

/// How one motion is seen: the side-view axes and where its floor is.
struct RowView {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitX();  // screen right: the walking direction
  Eigen::Vector3d toward_viewer = Eigen::Vector3d::UnitZ();
  double floor_units = 0.0;  // lowest drawn point over all frames, along `up`
  double metres_per_unit = 1.0;
  std::vector<bool> drawn;  // joints drawn (strict ancestors of the translation joint are not)
  std::vector<BodySide> sides;
  int head = -1;
};

/// A figure projected to the side view, in metres: x along `forward` relative to the root,
/// y above the floor, depth toward the viewer.
struct Projected {
  std::vector<Eigen::Vector3d> joints;  // (x, y, depth) per joint
  bool has_head = false;
  Eigen::Vector3d head;
};

int find_head(const kinematics::Skeleton& sk) {
  for (int j = 0; j < sk.joint_count(); ++j) {
    const std::string n = lower(sk.joint_names[static_cast<std::size_t>(j)]);
    if (n.find("head") != std::string::npos && n.find("site") == std::string::npos &&
        n.find("end") == std::string::npos && n.find("top") == std::string::npos && n.find("nub") == std::string::npos)
      return j;
  }
  return -1;
}

RowView make_view(const StickMotion& m) {
  const kinematics::Skeleton& sk = m.skeleton;
  RowView v;
  const int J = sk.joint_count();
  const int u = std::clamp(sk.up_axis, 0, 2);
  v.up = Eigen::Vector3d::Unit(u);
  v.metres_per_unit = metres_per_unit(sk.length_unit);
  v.drawn.assign(static_cast<std::size_t>(J), true);
  for (int a = sk.parents[static_cast<std::size_t>(sk.translation_joint)]; a >= 0;
       a = sk.parents[static_cast<std::size_t>(a)])
    v.drawn[static_cast<std::size_t>(a)] = false;
  v.sides.resize(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j)
    v.sides[static_cast<std::size_t>(j)] = body_side(sk.joint_names[static_cast<std::size_t>(j)]);
  v.head = find_head(sk);

  // Walking direction: principal axis of the root's horizontal track over the observed
  // frames (rows that share their observed frames then share their view), all frames when
  // fewer than two are observed.
  const int n = m.observed_frames >= 2 ? std::min(m.observed_frames, m.frame_count()) : m.frame_count();
  const int root = sk.translation_joint;
  auto horizontal = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(p - p.dot(v.up) * v.up); };
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int f = 0; f < n; ++f) mean += horizontal(m.positions[static_cast<std::size_t>(f)].row(root).transpose());
  mean /= std::max(n, 1);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int f = 0; f < n; ++f) {
    const Eigen::Vector3d d = horizontal(m.positions[static_cast<std::size_t>(f)].row(root).transpose()) - mean;
    cov += d * d.transpose();
  }
  cov /= std::max(n, 1);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const double spread_m = std::sqrt(std::max(eig.eigenvalues()[2], 0.0)) * v.metres_per_unit;
  if (spread_m > kTravelThresholdM) {
    v.forward = horizontal(eig.eigenvectors().col(2)).normalized();
    const Eigen::Vector3d net =
        m.positions[static_cast<std::size_t>(n - 1)].row(root).transpose() - m.positions[0].row(root).transpose();
    if (net.dot(v.forward) < 0.0) v.forward = -v.forward;
  } else {
    // In place: forward from the body's right-to-left axis (left x up), so that it faces right too.
    int left = -1, right = -1;
    for (int j = 0; j < J; ++j) {
      const int p = sk.parents[static_cast<std::size_t>(j)];
      if (!v.drawn[static_cast<std::size_t>(j)] || p < 0 || v.sides[static_cast<std::size_t>(p)] != BodySide::kCentre)
        continue;
      if (left < 0 && v.sides[static_cast<std::size_t>(j)] == BodySide::kLeft) left = j;
      if (right < 0 && v.sides[static_cast<std::size_t>(j)] == BodySide::kRight) right = j;
    }
    Eigen::Vector3d lateral = Eigen::Vector3d::Zero();
    if (left >= 0 && right >= 0)
      for (int f = 0; f < m.frame_count(); ++f)
        lateral += horizontal(
            (m.positions[static_cast<std::size_t>(f)].row(left) - m.positions[static_cast<std::size_t>(f)].row(right))
                .transpose());
    if (lateral.norm() > 1e-9)
      v.forward = lateral.normalized().cross(v.up);  // left x up = forward (right-handed frame)
    else
      v.forward = Eigen::Vector3d::Unit((u + 1) % 3);
  }
  v.toward_viewer = v.forward.cross(v.up);  // the person's right side faces the viewer

  v.floor_units = std::numeric_limits<double>::infinity();
  for (const auto& p : m.positions)
    for (int j = 0; j < J; ++j)
      if (v.drawn[static_cast<std::size_t>(j)]) v.floor_units = std::min(v.floor_units, p.row(j).dot(v.up.transpose()));
  return v;
}

Projected project(const StickMotion& m, const RowView& v, int frame) {
  const kinematics::Skeleton& sk = m.skeleton;
  const kinematics::JointPositions& P = m.positions[static_cast<std::size_t>(frame)];
  const Eigen::Vector3d root = P.row(sk.translation_joint).transpose();
  auto to_view = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    const Eigen::Vector3d rel = p - root;
    return Eigen::Vector3d(rel.dot(v.forward), p.dot(v.up) - v.floor_units, rel.dot(v.toward_viewer)) *
           v.metres_per_unit;
  };
  Projected out;
  out.joints.reserve(static_cast<std::size_t>(sk.joint_count()));
  for (int j = 0; j < sk.joint_count(); ++j) out.joints.push_back(to_view(P.row(j).transpose()));
  if (v.head >= 0) {
    const Eigen::Vector3d head = P.row(v.head).transpose();
    Eigen::Vector3d dir = Eigen::Vector3d::Zero();
    for (int c = v.head + 1; c < sk.joint_count() && dir.isZero(); ++c)
      if (sk.parents[static_cast<std::size_t>(c)] == v.head) {
        const Eigen::Vector3d d = P.row(c).transpose() - head;
        if (d.norm() > 1e-9) dir = d.normalized();
      }
    const int parent = sk.parents[static_cast<std::size_t>(v.head)];
    if (dir.isZero() && parent >= 0) {
      const Eigen::Vector3d d = head - P.row(parent).transpose();
      if (d.norm() > 1e-9) dir = d.normalized();
    }
    if (dir.isZero()) dir = v.up;
    out.has_head = true;
    out.head = to_view(head + dir * (kHeadRadiusM / v.metres_per_unit));
  }
  return out;
}

std::vector<int> default_frames(const std::vector<StickMotion>& motions) {
  int shortest = motions.front().frame_count();
  for (const auto& m : motions) shortest = std::min(shortest, m.frame_count());
  // One step for all columns, so that equal gaps mean equal times.
  const int step = std::max(1, (shortest - 1 + kDefaultMaxColumns - 2) / (kDefaultMaxColumns - 1));
  std::vector<int> frames;
  for (int f = 0; f < shortest; f += step) frames.push_back(f);
  return frames;
}

void validate(const std::vector<StickMotion>& motions, const std::vector<int>& frames) {
  if (motions.empty()) throw InputError("render", "no motions to draw: give at least one");
  if (frames.empty()) throw InputError("render", "no frames to draw");
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i] <= frames[i - 1])
      throw InputError("render", "frames must increase, got " + std::to_string(frames[i - 1]) + " then " +
                                     std::to_string(frames[i]));
  for (const auto& m : motions) {
    m.skeleton.validate();
    if (m.frame_count() == 0) throw InputError(m.label, "has no frames");
    for (int f : frames)
      if (f < 0 || f >= m.frame_count())
        throw InputError(m.label, "frame " + std::to_string(f) + " is out of range: the motion has " +
                                      std::to_string(m.frame_count()) + " frames (0.." +
                                      std::to_string(m.frame_count() - 1) + ")");
    for (int f = 0; f < m.frame_count(); ++f) {
      const auto& p = m.positions[static_cast<std::size_t>(f)];
      if (p.rows() != m.skeleton.joint_count())
        throw InputError(m.label, "frame " + std::to_string(f) + ": " + std::to_string(p.rows()) +
                                      " joint positions, the skeleton has " + std::to_string(m.skeleton.joint_count()) +
                                      " joints");
      if (!p.allFinite()) throw InputError(m.label, "frame " + std::to_string(f) + ": joint positions are not finite");
    }
  }
}

std::string time_text(double t_s, int decimals) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*f s", decimals, t_s);
  return buffer;
}

/// Everything the drawing needs, computed once.
struct Plan {
  StickFigureLayout layout;
  std::vector<int> frames;
  std::vector<RowView> views;
  std::vector<std::vector<Projected>> figures;  // [row][column]
  double label_width = 0.0;
  double row_height = 0.0;
  bool times_per_row = false;  // rows differ in frame time: each row gets its own time labels
  int time_decimals = 2;
  bool any_observed = false, any_generated = false;
};

Plan make_plan(const std::vector<StickMotion>& motions, const StickFigureOptions& options) {
  Plan plan;
  plan.frames = options.frames.empty() && !motions.empty() ? default_frames(motions) : options.frames;
  validate(motions, plan.frames);
  if (!(options.figure_height_px > 10.0 && options.figure_height_px < 2000.0))
    throw InputError("render", "figure height must be between 10 and 2000 pixels");

  // Scale: the tallest figure of the picture gets figure_height_px.
  double max_height_m = 0.0, max_half_width_m = 0.0;
  for (const auto& m : motions) {
    plan.views.push_back(make_view(m));
    const RowView& v = plan.views.back();
    std::vector<Projected> row;
    for (int f : plan.frames) {
      row.push_back(project(m, v, f));
      const Projected& p = row.back();
      for (std::size_t j = 0; j < p.joints.size(); ++j)
        if (v.drawn[j]) {
          max_height_m = std::max(max_height_m, p.joints[j].y());
          max_half_width_m = std::max(max_half_width_m, std::abs(p.joints[j].x()));
        }
      if (p.has_head) {
        max_height_m = std::max(max_height_m, p.head.y() + kHeadRadiusM);
        max_half_width_m = std::max(max_half_width_m, std::abs(p.head.x()) + kHeadRadiusM);
      }
      if (m.is_observed(f))
        plan.any_observed = true;
      else
        plan.any_generated = true;
    }
    plan.figures.push_back(std::move(row));
  }
  const double ppm = options.figure_height_px / std::max(max_height_m, 0.05);

  for (const auto& m : motions)
    if (std::abs(m.frame_time_s - motions.front().frame_time_s) > 1e-9) plan.times_per_row = true;
  for (const auto& m : motions)
    for (std::size_t c = 1; c < plan.frames.size(); ++c)
      if ((plan.frames[c] - plan.frames[c - 1]) * m.frame_time_s < 0.0095) plan.time_decimals = 3;

  // Text widths decide the label column and the narrowest column.
  Canvas measure(1, 1);
  measure.set_font(kLabelFontPx, true);
  for (const auto& m : motions) plan.label_width = std::max(plan.label_width, measure.text_width(m.label));
  plan.label_width = plan.label_width > 0.0 ? plan.label_width + 18.0 : 0.0;
  measure.set_font(kTimeFontPx);
  double time_width = 0.0;
  for (const auto& m : motions)
    time_width =
        std::max(time_width, measure.text_width(time_text(plan.frames.back() * m.frame_time_s, plan.time_decimals)));

  const double column_width =
      std::ceil(std::max({2.0 * max_half_width_m * ppm + 12.0, time_width + 10.0, 0.25 * options.figure_height_px}));
  plan.row_height =
      std::ceil(kRowPadTopPx + options.figure_height_px + kRowPadBottomPx + (plan.times_per_row ? kTimeLabelsPx : 0.0));
  const double top = kMarginPx + kHeaderPx;
  const double left = kMarginPx + plan.label_width;
  const auto columns = plan.frames.size();

  StickFigureLayout& layout = plan.layout;
  layout.pixels_per_metre = ppm;
  layout.width_px = static_cast<int>(std::ceil(left + columns * column_width + kMarginPx));
  layout.height_px = static_cast<int>(
      std::ceil(top + motions.size() * plan.row_height + (plan.times_per_row ? 0.0 : kTimeLabelsPx) + kMarginPx));
  // The header's legend must fit beside the title.
  Canvas title_measure(1, 1);
  title_measure.set_font(kTitleFontPx, true);
  const double header_width = 2 * kMarginPx + title_measure.text_width(options.title) + 220.0;
  layout.width_px = std::max(layout.width_px, static_cast<int>(std::ceil(header_width)));

  for (std::size_t r = 0; r < motions.size(); ++r)
    for (std::size_t c = 0; c < columns; ++c) {
      StickFigureCell cell;
      cell.row = static_cast<int>(r);
      cell.column = static_cast<int>(c);
      cell.frame = plan.frames[c];
      cell.observed = motions[r].is_observed(cell.frame);
      cell.x = left + c * column_width;
      cell.y = top + r * plan.row_height;
      cell.width = column_width;
      cell.height = kRowPadTopPx + options.figure_height_px + kRowPadBottomPx;
      cell.floor_y = cell.y + kRowPadTopPx + options.figure_height_px;
      layout.cells.push_back(cell);
    }
  return plan;
}

void draw_figure(const Canvas& canvas, const StickMotion& m, const RowView& v, const Projected& p,
                 const StickFigureCell& cell, double ppm, double line_width) {
  cairo_t* cr = canvas.cr();
  const Rgb base = cell.observed ? kObservedColour : kGeneratedColour;
  const double cx = cell.x + cell.width / 2.0;
  auto sx = [&](const Eigen::Vector3d& q) { return cx + q.x() * ppm; };
  auto sy = [&](const Eigen::Vector3d& q) { return cell.floor_y - q.y() * ppm; };

  struct Stroke {
    double depth;
    int joint;  // bone parent -> joint; -1: the head
  };
  std::vector<Stroke> strokes;
  const kinematics::Skeleton& sk = m.skeleton;
  for (int j = 0; j < sk.joint_count(); ++j) {
    const int parent = sk.parents[static_cast<std::size_t>(j)];
    if (parent < 0 || !v.drawn[static_cast<std::size_t>(j)] || !v.drawn[static_cast<std::size_t>(parent)]) continue;
    const Eigen::Vector3d& a = p.joints[static_cast<std::size_t>(parent)];
    const Eigen::Vector3d& b = p.joints[static_cast<std::size_t>(j)];
    if ((a - b).norm() < 1e-6) continue;  // zero-length bones (H3.6M "Site" joints)
    strokes.push_back({(a.z() + b.z()) / 2.0, j});
  }
  if (p.has_head) strokes.push_back({p.head.z(), -1});
  std::stable_sort(strokes.begin(), strokes.end(), [](const Stroke& x, const Stroke& y) { return x.depth < y.depth; });

  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_width(cr, line_width);
  for (const Stroke& s : strokes) {
    if (s.joint < 0) {
      canvas.set_colour(base);
      cairo_new_path(cr);
      cairo_arc(cr, sx(p.head), sy(p.head), kHeadRadiusM * ppm, 0.0, 2.0 * kPi);
      cairo_fill(cr);
      continue;
    }
    const int parent = sk.parents[static_cast<std::size_t>(s.joint)];
    canvas.set_colour(side_shade(base, v.sides[static_cast<std::size_t>(s.joint)]));
    canvas.line(sx(p.joints[static_cast<std::size_t>(parent)]), sy(p.joints[static_cast<std::size_t>(parent)]),
                sx(p.joints[static_cast<std::size_t>(s.joint)]), sy(p.joints[static_cast<std::size_t>(s.joint)]));
  }
}

void draw_legend(const Canvas& canvas, const Plan& plan, double right_x, double y) {
  std::vector<std::pair<std::string, Rgb>> entries;
  if (plan.any_observed) entries.emplace_back("observed", kObservedColour);
  if (plan.any_generated) entries.emplace_back("generated", kGeneratedColour);
  canvas.set_font(kLabelFontPx);
  constexpr double kSwatch = 22.0, kGap = 6.0, kSpacing = 18.0;
  double width = 0.0;
  for (const auto& e : entries) width += kSwatch + kGap + canvas.text_width(e.first) + kSpacing;
  double x = right_x - width + kSpacing;
  cairo_set_line_cap(canvas.cr(), CAIRO_LINE_CAP_ROUND);
  for (const auto& e : entries) {
    cairo_set_line_width(canvas.cr(), 4.0);
    canvas.set_colour(e.second);
    canvas.line(x, y, x + kSwatch, y);
    canvas.set_colour({0.15, 0.15, 0.15});
    canvas.text(e.first, x + kSwatch + kGap, y);
    x += kSwatch + kGap + canvas.text_width(e.first) + kSpacing;
  }
}

}  // namespace

BodySide body_side(std::string_view joint_name) {
  const auto colon = joint_name.rfind(':');  // a namespace such as "mixamorig:"
  const std::string_view name = colon == std::string_view::npos ? joint_name : joint_name.substr(colon + 1);
  const std::string n = lower(name);
  // "LHand", "RFoot": a capital L or R followed by another capital.
  const bool capital_pair = name.size() > 1 && std::isupper(static_cast<unsigned char>(name[1]));
  const auto on_side = [&](const char* word, char letter) {
    const std::string l(1, letter);
    return starts_with(n, word) || starts_with(n, (l + "_").c_str()) || ends_with(n, "_" + l) ||
           (capital_pair && n[0] == letter);
  };
  if (on_side("left", 'l')) return BodySide::kLeft;
  if (on_side("right", 'r')) return BodySide::kRight;
  return BodySide::kCentre;
}

Rgb side_shade(Rgb colour, BodySide side) {
  switch (side) {
    case BodySide::kLeft:
      return mix(colour, {1.0, 1.0, 1.0}, 0.35);
    case BodySide::kRight:
      return mix(colour, {0.0, 0.0, 0.0}, 0.25);
    case BodySide::kCentre:
      break;
  }
  return colour;
}

StickMotion stick_motion(const bvh::Motion& motion, std::string label) {
  StickMotion out;
  out.label = std::move(label);
  out.skeleton = motion.skeleton;
  out.frame_time_s = motion.frame_time_s;
  out.positions.reserve(static_cast<std::size_t>(motion.frame_count()));
  for (int f = 0; f < motion.frame_count(); ++f) out.positions.push_back(bvh::joint_positions(motion, f));
  return out;
}

StickMotion stick_motion(const kinematics::PoseClip& clip, std::string label) {
  const int needed = kinematics::pose_dim(clip.skeleton.joint_count());
  if (clip.poses.cols() != needed)
    throw InputError(label, "poses of " + std::to_string(clip.poses.cols()) + " values, the skeleton (" +
                                std::to_string(clip.skeleton.joint_count()) + " joints) needs " +
                                std::to_string(needed));
  StickMotion out;
  out.label = std::move(label);
  out.skeleton = clip.skeleton;
  out.frame_time_s = clip.frame_time_s;
  out.positions.reserve(static_cast<std::size_t>(clip.frame_count()));
  for (int f = 0; f < clip.frame_count(); ++f)
    out.positions.push_back(kinematics::forward_kinematics(clip.skeleton, clip.poses.row(f).transpose()));
  return out;
}

StickFigureLayout stick_figure_layout(const std::vector<StickMotion>& motions, const StickFigureOptions& options) {
  return make_plan(motions, options).layout;
}

StickFigureLayout render_stick_figures(const std::vector<StickMotion>& motions, const StickFigureOptions& options,
                                       const std::filesystem::path& png_path) {
  const Plan plan = make_plan(motions, options);
  const StickFigureLayout& layout = plan.layout;
  Canvas canvas(layout.width_px, layout.height_px);
  cairo_t* cr = canvas.cr();
  const double ppm = layout.pixels_per_metre;
  const double line_width = std::max(1.5, options.figure_height_px / 50.0);
  const std::size_t columns = plan.frames.size();
  const Rgb ink{0.15, 0.15, 0.15};
  const Rgb faint{0.62, 0.62, 0.62};

  // Header: title left, legend right.
  const double header_y = kMarginPx + kHeaderPx / 2.0 - 4.0;
  if (!options.title.empty()) {
    canvas.set_colour(ink);
    canvas.set_font(kTitleFontPx, true);
    canvas.text(options.title, kMarginPx, header_y);
  }
  draw_legend(canvas, plan, layout.width_px - kMarginPx, header_y);

  for (std::size_t r = 0; r < motions.size(); ++r) {
    const StickFigureCell& first = layout.cells[r * columns];
    const StickFigureCell& last = layout.cells[r * columns + columns - 1];

    // Row label, centred on the figures' middle.
    canvas.set_colour(ink);
    canvas.set_font(kLabelFontPx, true);
    canvas.text(motions[r].label, kMarginPx, first.floor_y - options.figure_height_px / 2.0);

    // Floor.
    canvas.set_colour({0.78, 0.78, 0.78});
    cairo_set_line_width(cr, 1.5);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    canvas.line(first.x + 4.0, first.floor_y + 0.5 * line_width, last.x + last.width - 4.0,
                first.floor_y + 0.5 * line_width);

    // Observed | generated boundary.
    for (std::size_t c = 1; c < columns; ++c) {
      const StickFigureCell& a = layout.cells[r * columns + c - 1];
      const StickFigureCell& b = layout.cells[r * columns + c];
      if (a.observed && !b.observed) {
        const double dash[] = {4.0, 4.0};
        cairo_set_dash(cr, dash, 2, 0.0);
        canvas.set_colour(faint);
        cairo_set_line_width(cr, 1.0);
        canvas.line(std::round(b.x) + 0.5, b.y + 2.0, std::round(b.x) + 0.5, b.floor_y + 4.0);
        cairo_set_dash(cr, nullptr, 0, 0.0);
      }
    }

    for (std::size_t c = 0; c < columns; ++c) {
      const StickFigureCell& cell = layout.cells[r * columns + c];
      draw_figure(canvas, motions[r], plan.views[r], plan.figures[r][c], cell, ppm, line_width);
    }

    // Time of each column: under every row when the rows' frame rates differ, else once at the bottom.
    if (plan.times_per_row || r + 1 == motions.size()) {
      canvas.set_font(kTimeFontPx);
      canvas.set_colour({0.35, 0.35, 0.35});
      for (std::size_t c = 0; c < columns; ++c) {
        const StickFigureCell& cell = layout.cells[r * columns + c];
        canvas.text(time_text(cell.frame * motions[r].frame_time_s, plan.time_decimals), cell.x + cell.width / 2.0,
                    cell.floor_y + kRowPadBottomPx + kTimeLabelsPx / 2.0, 0.5);
      }
    }
  }
  canvas.write_png(png_path);
  return layout;
}

}  // namespace stylecast::render
