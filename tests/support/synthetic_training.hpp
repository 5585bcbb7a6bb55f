#pragma once
// A tiny skeleton, synthetic multi-style takes and a seconds-long trainer configuration, for the
// tests of the model (tests/unit/model) and of its trainer (tests/unit/train).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "stylecast/model/motion_model.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::test {

namespace fs = std::filesystem;
using kinematics::PoseSequence;
using model::ModelInfo;

/// A 4-joint chain, Y up, the root carrying the translation.
inline kinematics::Skeleton chain_skeleton(double bone = 10.0) {
  kinematics::Skeleton s;
  s.joint_names = {"root", "a", "b", "c"};
  s.parents = {-1, 0, 1, 2};
  s.offsets = {Eigen::Vector3d::Zero(), {0, bone, 0}, {0, bone, 0}, {0, bone, 0}};
  s.end_sites.assign(4, std::nullopt);
  s.rotation_orders.assign(4, kinematics::EulerOrder::kZXY);
  s.translation_joint = 0;
  s.up_axis = 1;
  return s;
}

/// A "take": joints swinging with a take-specific frequency and amplitude (its style), the
/// root walking forward with a slow turn.
inline PoseSequence synthetic_take(int frames, double freq, double amp, double phase) {
  PoseSequence p = PoseSequence::Zero(frames, kinematics::pose_dim(4));
  for (int f = 0; f < frames; ++f) {
    const double t = f / 25.0;
    const double heading = 0.2 * t;
    p(f, 0) = 30.0 * t * std::sin(heading);
    p(f, 1) = 90.0 + 2.0 * std::sin(2 * M_PI * freq * t + phase);
    p(f, 2) = 30.0 * t * std::cos(heading);
    p(f, 4) = heading;  // root yaw about Y
    for (int j = 1; j < 4; ++j) {
      p(f, 3 + 3 * j) = amp * std::sin(2 * M_PI * freq * t + phase + j);
      p(f, 5 + 3 * j) = 0.5 * amp * std::cos(2 * M_PI * freq * t + phase - j);
    }
  }
  return p;
}

inline ModelInfo small_info(bool canonicalise) {
  ModelInfo info;
  info.skeleton = chain_skeleton();
  info.frame_time_s = 1.0 / 25.0;
  info.config.hidden = 16;
  info.config.behavior_hidden = 8;
  info.config.latent = 4;
  info.config.history = 10;
  info.config.window = 4;
  info.config.horizon = 8;
  info.config.demo_length = 12;
  info.config.demo_min = 6;
  info.config.canonicalise = canonicalise;
  info.config.local_motion = canonicalise;
  const int P = info.model_dim();
  for (int i = 0; i < P; ++i) info.normalisation.dims.push_back(i);
  info.normalisation.mean = Eigen::VectorXf::Zero(P);
  info.normalisation.std = Eigen::VectorXf::Constant(P, 0.5f);
  info.normalisation.velocity_std = Eigen::VectorXf::Constant(P, 0.05f);
  return info;
}

inline train::TrainingData synthetic_data() {
  train::TrainingData d;
  d.skeleton = chain_skeleton();
  d.frame_time_s = 1.0 / 25.0;
  const double freqs[] = {0.5, 0.8, 1.2, 1.6};
  const double amps[] = {0.6, 0.3, 0.5, 0.2};
  for (int i = 0; i < 4; ++i) {
    d.train.push_back({"take" + std::to_string(i), synthetic_take(120, freqs[i], amps[i], 0.3 * i)});
    d.validation.push_back({"val" + std::to_string(i), synthetic_take(60, freqs[i], amps[i], 1.0 + i)});
  }
  d.summary = "synthetic";
  return d;
}

inline train::TrainerConfig tiny_config(const fs::path& dir, int steps, double lambda_info) {
  train::TrainerConfig c;
  c.data.kind = "h36m";
  c.model = small_info(false).config;
  c.train.steps = steps;
  c.train.batch = 8;
  c.train.lr = 3e-3;
  c.train.lr_decay = "none";
  c.train.lambda_info = lambda_info;
  c.train.validate_every = 10;
  c.train.validation_samples = 16;
  c.train.log_every = 5;
  c.train.checkpoint_every = 20;
  c.train.threads = 1;
  c.train.checkpoint_dir = dir / "checkpoint";
  c.source = "synthetic.yaml";
  return c;
}

inline fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("stylecast_model_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Columns of train_log.csv rows with a value in `column`.
inline std::vector<double> csv_column(const fs::path& csv, const std::string& column) {
  std::ifstream is(csv);
  std::string line;
  std::getline(is, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) header.push_back(cell);
  }
  const auto idx = std::find(header.begin(), header.end(), column) - header.begin();
  std::vector<double> out;
  while (std::getline(is, line)) {
    std::stringstream ss(line);
    std::string cell;
    for (long i = 0; std::getline(ss, cell, ','); ++i)
      if (i == idx && !cell.empty()) out.push_back(std::stod(cell));
  }
  return out;
}

}  // namespace stylecast::test
