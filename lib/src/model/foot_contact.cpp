// Adaptation's foot-contact term, linearised around the demonstration (foot_contact.hpp).
#include "stylecast/model/foot_contact.hpp"

#include <algorithm>
#include <cctype>
#include <stdexcept>
#include <string>

#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::model {

std::vector<int> foot_joints(const kinematics::Skeleton& s) {
  std::vector<int> feet;
  for (int j = 0; j < s.joint_count(); ++j) {
    std::string n = s.joint_names[j];
    std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (n.find("foot") != std::string::npos || n.find("toe") != std::string::npos) feet.push_back(j);
  }
  return feet;
}

namespace {

/// The feet's world positions of one model row (pose_dim + 1 wide; the canonical frame's
/// horizontal rotation and offset do not change a slide's length).
kinematics::JointPositions positions(const ModelInfo& info, const Eigen::RowVectorXd& row) {
  const PoseSequence world = world_rows(info, PoseSequence(row), kinematics::CanonicalFrame{}, nullptr);
  return kinematics::forward_kinematics(info.skeleton, world.row(0).transpose());
}

}  // namespace

FootContactTerm foot_contact_term(const ModelInfo& info, const PoseSequence& demo, const std::vector<PoseSequence>& rows,
                                  int history, int frames, double weight) {
  FootContactTerm term;
  term.weight = weight;
  const auto& skel = info.skeleton;
  const std::vector<int> feet = foot_joints(skel);
  if (weight <= 0 || feet.empty() || rows.empty() || history < 1) return term;
  const int up = skel.up_axis, ax = (up + 1) % 3, ay = (up + 2) % 3;
  const double mm = kinematics::millimetres_per_unit(skel.length_unit);

  // A foot is down within 3 cm of its 5th-percentile height over the demonstration.
  std::vector<double> down(feet.size());
  {
    std::vector<std::vector<double>> heights(feet.size());
    for (Eigen::Index f = 0; f < demo.rows(); ++f) {
      const auto p = kinematics::forward_kinematics(skel, demo.row(f).transpose());
      for (std::size_t k = 0; k < feet.size(); ++k) heights[k].push_back(p(feet[k], up));
    }
    for (std::size_t k = 0; k < feet.size(); ++k) {
      auto& h = heights[k];
      std::nth_element(h.begin(), h.begin() + static_cast<long>(h.size() / 20), h.end());
      down[k] = h[h.size() / 20] + 30.0 / mm;
    }
  }

  const auto& dims = info.normalisation.dims;
  const int D = static_cast<int>(dims.size());
  // The modelled dims that move a foot at all (the spine and arms do not): the Jacobian's other
  // columns are zero, so only these are differenced.
  constexpr double kStep = 1e-4;  // central differences in model units (rad, length units)
  std::vector<int> moving;
  {
    const Eigen::RowVectorXd r = rows.front().row(history);
    for (int i = 0; i < D; ++i) {
      Eigen::RowVectorXd a = r, b = r;
      a[dims[i]] += kStep;
      b[dims[i]] -= kStep;
      const auto pa = positions(info, a), pb = positions(info, b);
      double change = 0;
      for (int j : feet) change = std::max(change, (pa.row(j) - pb.row(j)).cwiseAbs().maxCoeff());
      if (change > 1e-12) moving.push_back(i);
    }
  }

  struct Linear {  // a foot at one row: height (length units), Jacobian (mm per unit), J y
    double height = 0;
    Eigen::Vector2d jy = Eigen::Vector2d::Zero();
    Eigen::Matrix<float, 2, Eigen::Dynamic> J;
  };
  auto linearise = [&](const Eigen::RowVectorXd& r, std::vector<Linear>& out, bool with_jacobian) {
    const auto p0 = positions(info, r);
    out.assign(feet.size(), Linear{});
    for (std::size_t k = 0; k < feet.size(); ++k) {
      out[k].height = p0(feet[k], up);
      out[k].J = Eigen::Matrix<float, 2, Eigen::Dynamic>::Zero(2, D);
      out[k].jy.setZero();
    }
    if (!with_jacobian) return;
    for (int i : moving) {
      Eigen::RowVectorXd a = r, b = r;
      a[dims[i]] += kStep;
      b[dims[i]] -= kStep;
      const auto pa = positions(info, a), pb = positions(info, b);
      for (std::size_t k = 0; k < feet.size(); ++k) {
        const int j = feet[k];
        const Eigen::Vector2d d = mm / (2 * kStep) * Eigen::Vector2d(pa(j, ax) - pb(j, ax), pa(j, ay) - pb(j, ay));
        out[k].J.col(i) = d.cast<float>();
        out[k].jy += d * static_cast<double>(static_cast<float>(r[dims[i]]));
      }
    }
  };

  for (int e = 0; e < static_cast<int>(rows.size()); ++e) {
    const PoseSequence& w = rows[static_cast<std::size_t>(e)];
    if (w.rows() < history + frames) throw std::invalid_argument("foot_contact_term: an episode is shorter than its frames");
    std::vector<Linear> before, now;
    linearise(w.row(history - 1), before, false);  // the history's last frame: fixed, not generated
    std::vector<bool> was_down(feet.size());
    for (std::size_t k = 0; k < feet.size(); ++k) was_down[k] = before[k].height < down[k];
    for (int f = 0; f < frames; ++f) {
      const Eigen::RowVectorXd r = w.row(history + f);
      linearise(r, now, true);
      for (std::size_t k = 0; k < feet.size(); ++k) {
        const bool is_down = now[k].height < down[k];
        if (is_down && was_down[k]) {
          PlantedFoot pf;
          pf.episode = e;
          pf.frame = f;
          Eigen::Vector2d base = -now[k].jy;
          if (f > 0) base += before[k].jy;
          pf.base = base.cast<float>();
          pf.now = now[k].J;
          if (f > 0) pf.before = before[k].J;
          else pf.before.setZero(2, D);
          term.planted.push_back(std::move(pf));
        }
        was_down[k] = is_down;
      }
      before.swap(now);
    }
  }
  return term;
}

}  // namespace stylecast::model
