#pragma once
// spread.json beside model.json: how the node turns a window into a per-joint spread (node
// --spread; docs/node.md, "Spread"). Written by `stylecast eval spread --write` from the
// training split's validation takes, never from test takes.
//
// A window is rolled out again under K nearby styles b + offset_k (the offsets: the encoder's
// posterior standard deviation, averaged over the fit's demonstrations, times K fixed normal
// draws); s(f, j) is the RMS distance, over the K samples, of joint j at predicted frame f from
// its published position, divided by sqrt(3) (a per-axis figure); the published spread is
// sigma(f, j) = scale[f] * s(f, j), with scale[f] fitted so that the ball of radius 2 sigma
// around the published position holds `coverage` of the true positions on the fit's takes.
//
//   {"format": "stylecast-spread", "format_version": 1, "coverage": 0.95,
//    "frame_time_s": 0.0333, "latent_offsets": [[...Z values...], ... K rows],
//    "scale": [... one per predicted frame, frame 0 first ...], "fitted_on": "..."}
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace stylecast::model {

struct SpreadCalibration {
  std::vector<Eigen::VectorXf> latent_offsets;  ///< K offsets of b, latent-sized
  std::vector<double> scale;                    ///< per predicted frame (the last holds beyond)
  double coverage = 0.95;                       ///< of the 2-sigma ball on the fit's takes
  double frame_time_s = 0;                      ///< the model's, the frames `scale` counts
  std::string fitted_on;                        ///< which takes, how many windows

  int samples() const { return static_cast<int>(latent_offsets.size()); }
  /// The scale at `lead_s` seconds after the last observed frame (frame k is (k + 1) frame
  /// times ahead): the nearest calibrated frame, the last one beyond the calibrated horizon.
  double scale_at(double lead_s) const;
};

inline constexpr const char* kSpreadFile = "spread.json";

/// `dir`/spread.json, checked: sizes (every offset `latent` wide, 1 to 64 of them, scale
/// non-empty), finite, scale >= 0, 0 < coverage < 1, frame_time_s > 0.
/// @throws InputError naming the file (and, when it is missing, the command that writes it).
SpreadCalibration read_spread_calibration(const std::filesystem::path& dir, int latent);

/// Writes `dir`/spread.json (through a temporary name, then renamed).
void write_spread_calibration(const std::filesystem::path& dir, const SpreadCalibration& calibration);

}  // namespace stylecast::model
