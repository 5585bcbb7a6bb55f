// spread.json (model/spread_calibration.hpp): no libtorch here.
#include "stylecast/model/spread_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::model {
namespace {

using json = nlohmann::json;
constexpr int kFormatVersion = 1;
constexpr int kMaxSamples = 64;
constexpr std::size_t kMaxScaleFrames = 100000;

}  // namespace

double SpreadCalibration::scale_at(double lead_s) const {
  if (scale.empty()) return 0;
  const double k = std::round(lead_s / frame_time_s) - 1;  // frame k leads by (k + 1) frame times
  const auto i = static_cast<std::size_t>(std::clamp(k, 0.0, static_cast<double>(scale.size() - 1)));
  return scale[i];
}

SpreadCalibration read_spread_calibration(const std::filesystem::path& dir, int latent) {
  const std::filesystem::path path = dir / kSpreadFile;
  const std::string where = path.string();
  std::ifstream in(path);
  if (!in)
    throw InputError(where, "cannot read the spread calibration (write it with `stylecast eval spread --model " +
                                dir.string() + " --data DIR --write`)");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw InputError(where, std::string("not JSON: ") + e.what());
  }
  SpreadCalibration c;
  try {
    if (j.at("format").get<std::string>() != "stylecast-spread") throw InputError(where, "format is not stylecast-spread");
    if (j.at("format_version").get<int>() != kFormatVersion)
      throw InputError(where, "format_version " + j.at("format_version").dump() + " (this build reads 1)");
    c.coverage = j.at("coverage").get<double>();
    c.frame_time_s = j.at("frame_time_s").get<double>();
    c.scale = j.at("scale").get<std::vector<double>>();
    c.fitted_on = j.value("fitted_on", std::string());
    for (const auto& row : j.at("latent_offsets")) {
      const auto v = row.get<std::vector<float>>();
      c.latent_offsets.push_back(Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size())));
    }
  } catch (const json::exception& e) {
    throw InputError(where, std::string("bad field: ") + e.what());
  }
  if (!(c.coverage > 0 && c.coverage < 1)) throw InputError(where, "coverage must be in (0, 1)");
  if (!(c.frame_time_s > 0) || !std::isfinite(c.frame_time_s)) throw InputError(where, "frame_time_s must be positive");
  if (c.scale.empty() || c.scale.size() > kMaxScaleFrames) throw InputError(where, "scale needs 1 to 100000 values");
  for (double s : c.scale)
    if (!std::isfinite(s) || s < 0) throw InputError(where, "scale values must be finite and >= 0");
  if (c.latent_offsets.empty() || c.samples() > kMaxSamples)
    throw InputError(where, "latent_offsets needs 1 to " + std::to_string(kMaxSamples) + " rows");
  for (const auto& o : c.latent_offsets) {
    if (o.size() != latent)
      throw InputError(where, "a latent offset has " + std::to_string(o.size()) + " values, the model's latent " +
                                  std::to_string(latent));
    if (!o.allFinite()) throw InputError(where, "latent offsets must be finite");
  }
  return c;
}

void write_spread_calibration(const std::filesystem::path& dir, const SpreadCalibration& c) {
  json offsets = json::array();
  for (const auto& o : c.latent_offsets) offsets.push_back(std::vector<float>(o.data(), o.data() + o.size()));
  const json j = {{"format", "stylecast-spread"}, {"format_version", kFormatVersion},
                  {"coverage", c.coverage},       {"frame_time_s", c.frame_time_s},
                  {"latent_offsets", offsets},    {"scale", c.scale},
                  {"fitted_on", c.fitted_on}};
  write_file_atomically(dir / kSpreadFile, j.dump(2) + "\n");
}

}  // namespace stylecast::model
