#include "stylecast/kinematics/rotation.hpp"

#include <cctype>
#include <cmath>

namespace stylecast::kinematics {
namespace {

constexpr int kAxes[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

const int* axes_of(EulerOrder order) { return kAxes[static_cast<int>(order)]; }

// Cyclic orders (XYZ, YZX, ZXY) and anti-cyclic ones differ only in signs.
double parity(const int* a) { return ((a[1] - a[0] + 3) % 3 == 1) ? 1.0 : -1.0; }

Eigen::Matrix3d elementary(int axis, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d k;
  k << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return k;
}

}  // namespace

std::string to_string(EulerOrder order) {
  const int* a = axes_of(order);
  std::string s(3, ' ');
  for (int i = 0; i < 3; ++i) s[i] = static_cast<char>('X' + a[i]);
  return s;
}

std::optional<EulerOrder> parse_euler_order(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  for (EulerOrder order : kAllEulerOrders) {
    const std::string name = to_string(order);
    bool same = true;
    for (int i = 0; i < 3; ++i) same = same && std::toupper(static_cast<unsigned char>(text[i])) == name[i];
    if (same) return order;
  }
  return std::nullopt;
}

int euler_axis(EulerOrder order, int i) { return axes_of(order)[i]; }

Eigen::Matrix3d euler_to_matrix(const Eigen::Vector3d& angles_rad, EulerOrder order) {
  const int* a = axes_of(order);
  return elementary(a[0], angles_rad[0]) * elementary(a[1], angles_rad[1]) * elementary(a[2], angles_rad[2]);
}

Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& R, EulerOrder order) {
  // R = R_i(a) R_j(b) R_k(c). With s the parity of (i, j, k):
  //   R(i,k) = s sin b,  R(j,k) = -s sin a cos b,  R(k,k) = cos a cos b,
  //   R(i,j) = -s cos b sin c,  R(i,i) = cos b cos c.
  const int* ax = axes_of(order);
  const int i = ax[0], j = ax[1], k = ax[2];
  const double s = parity(ax);
  const double cos_b = std::hypot(R(i, i), R(i, j));
  const double b = std::atan2(s * R(i, k), cos_b);
  double a, c;
  if (cos_b > 1e-12) {
    a = std::atan2(-s * R(j, k), R(k, k));
    c = std::atan2(-s * R(i, j), R(i, i));
  } else {
    // Gimbal lock: only a +- c is determined; put it all in a.
    c = 0.0;
    a = std::atan2(s * R(k, j), R(j, j));
  }
  return {a, b, c};
}

Eigen::Matrix3d expmap_to_matrix(const Eigen::Vector3d& expmap) {
  const double theta = expmap.norm();
  if (theta < 1e-8) {
    const Eigen::Matrix3d k = skew(expmap);
    return Eigen::Matrix3d::Identity() + k + 0.5 * k * k;
  }
  const Eigen::Matrix3d k = skew(expmap / theta);
  return Eigen::Matrix3d::Identity() + std::sin(theta) * k + (1.0 - std::cos(theta)) * k * k;
}

Eigen::Quaterniond expmap_to_quaternion(const Eigen::Vector3d& expmap) {
  const double theta = expmap.norm();
  if (theta < 1e-8) {
    Eigen::Quaterniond q(1.0, 0.5 * expmap.x(), 0.5 * expmap.y(), 0.5 * expmap.z());
    return q.normalized();
  }
  const Eigen::Vector3d v = std::sin(0.5 * theta) / theta * expmap;
  return Eigen::Quaterniond(std::cos(0.5 * theta), v.x(), v.y(), v.z());
}

Eigen::Vector3d quaternion_to_expmap(const Eigen::Quaterniond& q) {
  // Both branches are invariant to the quaternion's scale (atan2 and the ratios), so it is not
  // normalised first: this runs for every joint of every frame on the node's hot path.
  const double sign = q.w() < 0 ? -1.0 : 1.0;  // same rotation, angle in [0, pi]
  const Eigen::Vector3d v = sign * q.vec();
  const double w = sign * q.w();
  const double s = v.norm();
  if (s < 1e-12 * std::abs(w)) return 2.0 * v / w;
  return v * (2.0 * std::atan2(s, w) / s);
}

Eigen::Quaterniond matrix_to_quaternion(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

Eigen::Matrix3d quaternion_to_matrix(const Eigen::Quaterniond& q) { return q.normalized().toRotationMatrix(); }

Eigen::Vector3d matrix_to_expmap(const Eigen::Matrix3d& R) { return quaternion_to_expmap(matrix_to_quaternion(R)); }

Eigen::Vector3d rotmat2euler_martinez(const Eigen::Matrix3d& R) {
  // The benchmark's own formula (PROTOCOLS.md §1), special case included, so that our
  // numbers are comparable with every published Euler-error table.
  double e1, e2, e3;
  if (R(0, 2) == 1.0 || R(0, 2) == -1.0) {
    e3 = 0.0;
    const double delta = std::atan2(R(0, 1), R(0, 2));
    if (R(0, 2) == -1.0) {
      e2 = M_PI / 2.0;
      e1 = e3 + delta;
    } else {
      e2 = -M_PI / 2.0;
      e1 = -e3 + delta;
    }
  } else {
    e2 = -std::asin(R(0, 2));
    const double c = std::cos(e2);
    e1 = std::atan2(R(1, 2) / c, R(2, 2) / c);
    e3 = std::atan2(R(0, 1) / c, R(0, 0) / c);
  }
  return {e1, e2, e3};
}

}  // namespace stylecast::kinematics
