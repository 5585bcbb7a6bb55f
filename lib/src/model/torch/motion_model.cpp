// MotionModel: networks, inference, the model directory (model.json + weights.pt).
// One translation unit on purpose: every TU that includes torch costs ~20 s to compile.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "internal/model_files.hpp"
#include "internal/model_impl.hpp"
#include "model_json.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/foot_planting.hpp"

namespace stylecast::model {
namespace {

using json = nlohmann::json;
namespace F = torch::nn::functional;

torch::Tensor to_tensor(const Eigen::VectorXf& v) {
  return torch::from_blob(const_cast<float*>(v.data()), {static_cast<long>(v.size())}, torch::kFloat32).clone();
}

Eigen::VectorXf to_eigen(const torch::Tensor& t) {
  auto c = t.contiguous().to(torch::kFloat32);
  Eigen::VectorXf v(c.numel());
  std::memcpy(v.data(), c.data_ptr<float>(), sizeof(float) * c.numel());
  return v;
}

/// out (pre-filled with the last observed pose, double) += the generated displacement from
/// the last observed pose: float rounding of the input never reaches the output, so a
/// model that predicts zero velocity returns the last pose exactly.
void write_displacements(const torch::Tensor& gen, const torch::Tensor& last, const std::vector<int>& dims,
                         PoseSequence& out) {
  const torch::Tensor delta = (gen - last.unsqueeze(0)).contiguous();
  auto a = delta.accessor<float, 2>();
  for (Eigen::Index f = 0; f < out.rows(); ++f)
    for (std::size_t i = 0; i < dims.size(); ++i) out(f, dims[i]) += a[f][i];
}

int modelled_index(const std::vector<int>& dims, int k) {
  return static_cast<int>(std::find(dims.begin(), dims.end(), k) - dims.begin());
}

}  // namespace

void set_inference_threads(int threads) { torch::set_num_threads(std::max(1, threads)); }

// ---------------------------------------------------------------------------------------
// Networks

PolicyNetImpl::PolicyNetImpl(int dims, int hidden, int latent, int keys, int query_frames, bool residual) {
  encoder = register_module("encoder", torch::nn::GRU(torch::nn::GRUOptions(2 * dims, hidden)));
  const int memory_in = keys > 0 ? dims : 0;
  decoder = register_module("decoder",
                            torch::nn::GRUCell(torch::nn::GRUCellOptions(2 * dims + latent + memory_in, hidden)));
  head = register_module("head", torch::nn::Linear(hidden, dims));
  if (keys > 0) {
    const int in = query_frames * dims;
    memory_query = register_module("memory_query", torch::nn::Linear(torch::nn::LinearOptions(in, keys).bias(false)));
    memory_key = register_module("memory_key", torch::nn::Linear(torch::nn::LinearOptions(in, keys).bias(false)));
    if (residual) memory_gate = register_parameter("memory_gate", torch::zeros({dims}));
  }
  torch::NoGradGuard no_grad;
  head->weight.zero_();
  head->bias.zero_();
}

BehaviorEncoderImpl::BehaviorEncoderImpl(int dims, int hidden, int latent) {
  gru = register_module("gru", torch::nn::GRU(torch::nn::GRUOptions(2 * dims, hidden)));
  head = register_module("head", torch::nn::Linear(hidden, 2 * latent));
}

MotionModel::Impl::Impl(ModelInfo info_in, std::uint64_t seed) : info(std::move(info_in)) {
  validate_info(info);
  dims = static_cast<int>(info.normalisation.dims.size());
  mean = to_tensor(info.normalisation.mean);
  std = to_tensor(info.normalisation.std);
  velocity_std = to_tensor(info.normalisation.velocity_std);
  pose_mask = torch::ones({dims});
  if (info.config.local_motion) {
    const auto t = kinematics::trajectory_dims(info.skeleton);
    const auto& d = info.normalisation.dims;
    traj_forward = modelled_index(d, t.forward);
    traj_side = modelled_index(d, t.side);
    traj_heading = modelled_index(d, t.heading);
    for (int k : {traj_forward, traj_side, traj_heading}) pose_mask[k] = 0.0f;
    onehot_forward = torch::zeros({dims});
    onehot_forward[traj_forward] = 1.0f;
    onehot_side = torch::zeros({dims});
    onehot_side[traj_side] = 1.0f;
  }
  // torch's generator is global to the process: two models initialised at once (the ranks of
  // a data-parallel run in one process, as DataParallel.TwoRanks* runs them) would draw from
  // each other's seed. Found under ASan, where the two initialisations overlapped.
  static std::mutex init_mutex;
  std::lock_guard<std::mutex> lock(init_mutex);
  torch::manual_seed(seed);
  policy = PolicyNet(dims, info.config.hidden, info.config.latent, info.config.memory_keys, info.config.memory_query,
                     info.config.memory_residual);
  behavior = BehaviorEncoder(dims, info.config.behavior_hidden, info.config.latent);
}

std::vector<std::pair<std::string, torch::Tensor>> MotionModel::Impl::named_parameters() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : policy->named_parameters()) out.emplace_back("policy." + p.key(), p.value());
  for (const auto& p : behavior->named_parameters()) out.emplace_back("behavior." + p.key(), p.value());
  return out;
}

std::vector<torch::Tensor> MotionModel::Impl::parameters() const {
  std::vector<torch::Tensor> out;
  for (auto& [name, t] : named_parameters()) out.push_back(t);
  return out;
}

torch::Tensor MotionModel::Impl::rotate_horizontal(const torch::Tensor& v, const torch::Tensor& angle) const {
  const torch::Tensor vf = v.select(-1, traj_forward), vs = v.select(-1, traj_side);
  const torch::Tensor c = torch::cos(angle), s = torch::sin(angle);
  const torch::Tensor nf = c * vf - s * vs, ns = s * vf + c * vs;
  return v + (nf - vf).unsqueeze(-1) * onehot_forward + (ns - vs).unsqueeze(-1) * onehot_side;
}

torch::Tensor MotionModel::Impl::features(const torch::Tensor& poses, const torch::Tensor& previous) const {
  using torch::indexing::Slice;
  torch::Tensor prev = previous.defined() ? previous.unsqueeze(1) : poses.index({Slice(), Slice(0, 1)});
  torch::Tensor shifted = torch::cat({prev, poses.index({Slice(), Slice(0, -1)})}, 1);
  torch::Tensor vel = poses - shifted;
  torch::Tensor pose = (poses - mean) / std;
  if (local()) {
    vel = rotate_horizontal(vel, -shifted.select(-1, traj_heading));
    pose = pose * pose_mask;
  }
  torch::Tensor x = torch::cat({pose, vel / velocity_std}, 2);  // (B, T, 2D)
  return x.transpose(0, 1).contiguous();
}

torch::Tensor MotionModel::Impl::last_velocity(const torch::Tensor& history) const {
  const long T = history.size(1);
  torch::Tensor last = history.select(1, T - 1);
  if (T < 2) return torch::zeros_like(last);
  torch::Tensor prev = history.select(1, T - 2);
  torch::Tensor v = last - prev;
  return local() ? rotate_horizontal(v, -prev.select(-1, traj_heading)) : v;
}

std::pair<torch::Tensor, torch::Tensor> MotionModel::Impl::encode_behavior(const torch::Tensor& demo) const {
  auto out = behavior->gru->forward(features(demo));
  torch::Tensor h = std::get<1>(out).squeeze(0);  // (B, Hb)
  torch::Tensor stats = behavior->head->forward(h);
  auto parts = stats.chunk(2, 1);
  return {parts[0], parts[1].clamp(-10.0, 5.0)};
}

torch::Tensor MotionModel::Impl::encode_state(const torch::Tensor& history) const {
  const long B = history.size(0);
  torch::Tensor h0 = torch::zeros({1, B, info.config.hidden});
  return std::get<1>(policy->encoder->forward(features(history), h0));
}

MotionModel::Impl::Memory MotionModel::Impl::memory_of(const torch::Tensor& source, const torch::Tensor& history) const {
  const auto& c = info.config;
  const long T = source.size(1), B = source.size(0), M = c.memory_query, m = c.window;
  const long K = c.memory_slots(static_cast<int>(T));
  if (!c.has_memory() || K < 1 || history.size(1) < M) return {};
  // Velocity features of every frame (B, T, D), frame 0's (no velocity) never read.
  auto velocities = [&](const torch::Tensor& poses) { return features(poses).narrow(2, dims, dims).transpose(0, 1); };
  const torch::Tensor v = velocities(source);
  // Sub-sequences as (B, n, M, D) flattened frame-major (frame j, dim d at j D + d), the
  // layout the Eigen network reads its ring in.
  auto frames_of = [&](long start, long count, long length) {
    return v.narrow(1, start, count + length - 1).unfold(1, length, 1).permute({0, 1, 3, 2}).reshape({B, count, length * dims});
  };
  Memory out;
  out.keys = policy->memory_key->forward(frames_of(1, K, M));  // (B, K, keys)
  out.values = frames_of(1 + M, K, m);                        // (B, K, m D)
  const long Th = history.size(1);
  out.tail = velocities(history).narrow(1, Th - M, M).reshape({history.size(0), M * dims});
  if (out.keys.size(0) != out.tail.size(0)) {  // one demonstration for a batch of histories
    out.keys = out.keys.expand({out.tail.size(0), K, c.memory_keys});
    out.values = out.values.expand({out.tail.size(0), K, m * dims});
  }
  return out;
}

torch::Tensor MotionModel::Impl::attend(const Memory& memory, const torch::Tensor& tail) const {
  const long B = tail.size(0), m = info.config.window;
  const torch::Tensor q = policy->memory_query->forward(tail);  // (B, keys)
  const torch::Tensor scores = torch::bmm(memory.keys, q.unsqueeze(2)).squeeze(2) /
                               std::sqrt(static_cast<double>(info.config.memory_keys));  // (B, K)
  const torch::Tensor weights = torch::softmax(scores, 1);
  return torch::bmm(weights.unsqueeze(1), memory.values).squeeze(1).view({B, m, dims});
}

torch::Tensor MotionModel::Impl::rollout(torch::Tensor h, torch::Tensor pose, torch::Tensor velocity,
                                         const torch::Tensor& b, int frames, const Memory& memory) const {
  const int m = info.config.window;
  const bool memory_in = info.config.has_memory();
  const bool attending = memory.keys.defined();
  torch::Tensor tail = attending ? memory.tail.detach() : torch::Tensor();
  std::vector<torch::Tensor> out;
  for (int done = 0; done < frames; done += m) {
    torch::Tensor hd = h.squeeze(0);
    torch::Tensor window_start = pose;
    torch::Tensor attended;  // (B, m, D)
    if (attending) attended = attend(memory, tail);
    else if (memory_in) attended = torch::zeros({pose.size(0), m, dims});
    std::vector<torch::Tensor> window;
    for (int k = 0; k < m; ++k) {
      torch::Tensor p = (pose - mean) / std;
      if (local()) p = p * pose_mask;
      torch::Tensor x = memory_in ? torch::cat({p, velocity / velocity_std, b, attended.select(1, k)}, 1)
                                  : torch::cat({p, velocity / velocity_std, b}, 1);
      hd = policy->decoder->forward(x, hd);
      torch::Tensor out_k = policy->head->forward(hd);
      if (policy->memory_gate.defined()) out_k = out_k + policy->memory_gate * attended.select(1, k);
      velocity = out_k * velocity_std;
      // Local motion: the velocity is in the current pose's heading frame.
      pose = pose + (local() ? rotate_horizontal(velocity, pose.select(-1, traj_heading)) : velocity);
      window.push_back(pose);
    }
    torch::Tensor w = torch::stack(window, 1);  // (B, m, D)
    out.push_back(w);
    if (done + m < frames) {
      const torch::Tensor fed = features(w, window_start);  // (m, B, 2D)
      h = std::get<1>(policy->encoder->forward(fed, h));
      if (attending) {  // the next query: the last M frames' velocities, generated ones included
        const long B = tail.size(0), M = info.config.memory_query;
        const torch::Tensor generated = fed.narrow(2, dims, dims).transpose(0, 1).reshape({B, m * dims}).detach();
        tail = torch::cat({tail, generated}, 1).narrow(1, static_cast<long>(m) * dims, M * dims);
      }
    }
  }
  return torch::cat(out, 1).narrow(1, 0, frames);
}

torch::Tensor MotionModel::Impl::rollout_from(const torch::Tensor& history, const torch::Tensor& b, int frames,
                                              const torch::Tensor& demo) const {
  const long T = history.size(1);
  return rollout(encode_state(history), history.select(1, T - 1), last_velocity(history), b, frames,
                 memory_for(history, demo));
}

torch::Tensor MotionModel::Impl::modelled(const PoseSequence& poses) const {
  const auto& d = info.normalisation.dims;
  torch::Tensor t = torch::empty({static_cast<long>(poses.rows()), dims}, torch::kFloat32);
  auto a = t.accessor<float, 2>();
  for (Eigen::Index f = 0; f < poses.rows(); ++f)
    for (int i = 0; i < dims; ++i) a[f][i] = static_cast<float>(poses(f, d[i]));
  return t;
}

torch::Tensor MotionModel::Impl::demo_tensor(const PoseSequence& demo_in) const {
  const Eigen::Index L = std::min<Eigen::Index>(demo_in.rows(), info.config.demo_length);
  return modelled(model_rows(demo_in.topRows(L), 0, nullptr)).unsqueeze(0);
}

PoseSequence MotionModel::Impl::model_rows(const PoseSequence& poses, Eigen::Index reference,
                                           kinematics::CanonicalFrame* frame) const {
  return model::model_rows(info, poses, reference, frame);
}

PoseSequence MotionModel::Impl::world_rows(const PoseSequence& rows, const kinematics::CanonicalFrame& frame) const {
  return model::world_rows(info, rows, frame);
}

void check_poses(const ModelInfo& info, const PoseSequence& poses, const char* what, int min_frames) {
  if (poses.cols() != info.pose_dim())
    throw std::invalid_argument(std::string(what) + ": poses have " + std::to_string(poses.cols()) +
                                " values, the model's skeleton needs " + std::to_string(info.pose_dim()));
  if (poses.rows() < min_frames)
    throw std::invalid_argument(std::string(what) + ": needs at least " + std::to_string(min_frames) + " frames, got " +
                                std::to_string(poses.rows()));
  if (!poses.allFinite()) throw std::invalid_argument(std::string(what) + ": poses are not finite");
}

// ---------------------------------------------------------------------------------------
// PolicyState

PolicyState::PolicyState() : data_(std::make_unique<Data>()) {}
PolicyState::~PolicyState() = default;
PolicyState::PolicyState(const PolicyState& other) : data_(std::make_unique<Data>(*other.data_)) {
  if (data_->h.defined()) data_->h = data_->h.clone();
}
PolicyState& PolicyState::operator=(const PolicyState& other) {
  if (this != &other) *this = PolicyState(other);
  return *this;
}
PolicyState::PolicyState(PolicyState&&) noexcept = default;
PolicyState& PolicyState::operator=(PolicyState&&) noexcept = default;
long PolicyState::frames_observed() const { return data_->count; }
const PoseSequence& PolicyState::recent_frames() const { return data_->recent; }
PolicyState::Data& PolicyState::data() { return *data_; }
const PolicyState::Data& PolicyState::data() const { return *data_; }

// ---------------------------------------------------------------------------------------
// MotionModel

MotionModel::MotionModel(ModelInfo info, std::uint64_t seed) : impl_(std::make_unique<Impl>(std::move(info), seed)) {}
MotionModel::MotionModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MotionModel::~MotionModel() = default;
MotionModel::MotionModel(MotionModel&&) noexcept = default;
MotionModel& MotionModel::operator=(MotionModel&&) noexcept = default;

const ModelInfo& MotionModel::info() const { return impl_->info; }
void MotionModel::set_foot_planting(double max_step_mm) {
  if (!(max_step_mm >= 0)) throw std::invalid_argument("set_foot_planting: the step must be >= 0 mm a frame");
  impl_->info.config.foot_planting_mm = max_step_mm;
}
MotionModel::Impl& MotionModel::impl() { return *impl_; }
const MotionModel::Impl& MotionModel::impl() const { return *impl_; }

long MotionModel::parameter_count() const {
  long n = 0;
  for (const auto& t : impl_->parameters()) n += t.numel();
  return n;
}

void MotionModel::check_skeleton(const kinematics::Skeleton& skeleton, const std::string& source) const {
  const auto& mine = impl_->info.skeleton;
  if (skeleton_signature(skeleton) == skeleton_signature(mine)) return;
  const std::string model = impl_->source.empty() ? std::string("model") : impl_->source.string();
  std::ostringstream os;
  os << "skeleton does not match the model " << model << " (" << skeleton.joint_count() << " joints";
  if (skeleton.joint_count() > 0) os << ", root " << skeleton.joint_names[0];
  os << " vs the model's " << mine.joint_count() << " joints, root " << mine.joint_names[0] << ")";
  throw InputError(source, os.str());
}

Eigen::VectorXf MotionModel::encode_behavior(const PoseSequence& demo) const {
  check_poses(impl_->info, demo, "encode_behavior", 2);
  torch::NoGradGuard no_grad;
  return to_eigen(impl_->encode_behavior(impl_->demo_tensor(demo)).first.squeeze(0));
}

PoseSequence MotionModel::rollout(const PoseSequence& history_in, const Eigen::VectorXf& b, int frames) const {
  return rollout_with_demo(history_in, b, frames, nullptr);
}

PoseSequence MotionModel::rollout_with_demo(const PoseSequence& history_in, const Eigen::VectorXf& b, int frames,
                                            const PoseSequence* demo) const {
  const auto& info = impl_->info;
  check_poses(info, history_in, "rollout", 1);
  if (b.size() != info.config.latent)
    throw std::invalid_argument("rollout: b has " + std::to_string(b.size()) + " values, the model's latent is " +
                                std::to_string(info.config.latent));
  if (frames < 0) throw std::invalid_argument("rollout: negative frame count");
  const Eigen::Index T = std::min<Eigen::Index>(history_in.rows(), info.config.history);
  kinematics::CanonicalFrame frame;
  const PoseSequence history = impl_->model_rows(history_in.bottomRows(T), T - 1, &frame);
  PoseSequence out(frames, info.model_dim());
  for (int f = 0; f < frames; ++f) out.row(f) = history.row(T - 1);
  if (frames == 0) return out;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor x = impl_->modelled(history);
    const torch::Tensor demo_rows = demo && info.config.memory_from_demo ? impl_->demo_tensor(*demo) : torch::Tensor();
    torch::Tensor gen = impl_->rollout_from(x.unsqueeze(0), to_tensor(b).unsqueeze(0), frames, demo_rows).squeeze(0);
    write_displacements(gen, x[T - 1], info.normalisation.dims, out);
  }
  PoseSequence world = impl_->world_rows(out, frame);
  FootPlanter(info).plant(world);
  return world;
}

PoseSequence MotionModel::predict(const PoseSequence& history, int frames) const {
  check_poses(impl_->info, history, "predict", 1);
  if (history.rows() < 2) return rollout(history, Eigen::VectorXf::Zero(impl_->info.config.latent), frames);
  return rollout(history, encode_behavior(history), frames);
}

PoseSequence MotionModel::generate(const PoseSequence& initial, const PoseSequence& demo, int frames) const {
  return rollout_with_demo(initial, encode_behavior(demo), frames, &demo);
}

PolicyState MotionModel::new_state() const {
  PolicyState s;
  s.data().recent.resize(0, impl_->info.pose_dim());
  // A model that reads exactly its last `history` frames keeps no running encoder state:
  // rollout() re-encodes the recent frames.
  if (impl_->info.config.encoder_runs_on()) s.data().h = torch::zeros({1, 1, impl_->info.config.hidden});
  return s;
}

void MotionModel::observe(PolicyState& state, const Eigen::Ref<const Eigen::VectorXd>& pose) const {
  const auto& info = impl_->info;
  if (pose.size() != info.pose_dim())
    throw std::invalid_argument("observe: pose has " + std::to_string(pose.size()) + " values, the model needs " +
                                std::to_string(info.pose_dim()));
  if (!pose.allFinite()) throw std::invalid_argument("observe: pose is not finite");
  auto& d = state.data();
  if (d.recent.cols() != info.pose_dim()) d = new_state().data();
  const Eigen::Index n = d.recent.rows();
  if (d.h.defined()) {
    // Features of this frame after the previous one, both relative to the previous frame
    // (they are frame-invariant, so any reference gives the same values).
    torch::NoGradGuard no_grad;
    PoseSequence pair(n > 0 ? 2 : 1, info.pose_dim());
    if (n > 0) pair.row(0) = d.recent.row(n - 1);
    pair.row(pair.rows() - 1) = pose.transpose();
    const PoseSequence rows = impl_->model_rows(pair, 0, nullptr);
    torch::Tensor cur = impl_->modelled(rows.bottomRows(1)).unsqueeze(0);             // (1, 1, D)
    torch::Tensor prev = n > 0 ? impl_->modelled(rows.topRows(1)) : torch::Tensor();  // (1, D)
    d.h = std::get<1>(impl_->policy->encoder->forward(impl_->features(cur, prev), d.h));
  }
  if (n < info.config.history) {
    d.recent.conservativeResize(n + 1, Eigen::NoChange);
  } else {
    PoseSequence shifted = d.recent.bottomRows(n - 1);
    d.recent.topRows(n - 1) = shifted;
  }
  d.recent.row(d.recent.rows() - 1) = pose.transpose();
  ++d.count;
}

PoseSequence MotionModel::rollout(const PolicyState& state, const Eigen::VectorXf& b, int frames) const {
  const auto& info = impl_->info;
  const auto& d = state.data();
  if (d.count < 1) throw std::invalid_argument("rollout: the state has observed no frame");
  if (!d.h.defined()) return rollout(d.recent, b, frames);
  if (b.size() != info.config.latent) throw std::invalid_argument("rollout: b has the wrong size");
  const Eigen::Index T = d.recent.rows(), k = std::min<Eigen::Index>(T, 2);
  kinematics::CanonicalFrame frame;
  const PoseSequence rows = impl_->model_rows(d.recent.bottomRows(k), k - 1, &frame);
  PoseSequence out(frames, info.model_dim());
  for (int f = 0; f < frames; ++f) out.row(f) = rows.row(k - 1);
  if (frames == 0) return impl_->world_rows(out, frame);
  torch::NoGradGuard no_grad;
  torch::Tensor last2 = impl_->modelled(rows).unsqueeze(0);  // (1, k, D)
  torch::Tensor last = last2.select(1, k - 1);
  torch::Tensor gen =
      impl_->rollout(d.h, last, impl_->last_velocity(last2), to_tensor(b).unsqueeze(0), frames).squeeze(0);
  write_displacements(gen, last.squeeze(0), info.normalisation.dims, out);
  PoseSequence world = impl_->world_rows(out, frame);
  FootPlanter(info).plant(world);
  return world;
}

// ---------------------------------------------------------------------------------------
// Model directory (model.json: model_json.cpp)

void MotionModel::save(const std::filesystem::path& dir) const {
  const ParameterMap portable = parameters();
  write_network_directory(dir, "model.json", model_info_to_json(impl_->info, parameter_count()), impl_->named_parameters(),
                          "model", [&](const std::filesystem::path& bin) {
                            write_weights_file(bin, portable, parameter_shapes(impl_->info));
                          });
}

MotionModel MotionModel::load(const std::filesystem::path& dir) {
  ModelInfo info = read_model_info(dir);
  auto impl = std::make_unique<Impl>(std::move(info), 1);
  impl->source = dir;
  read_weights(dir / "weights.pt", impl->named_parameters(), "model.json");
  return MotionModel(std::move(impl));
}

}  // namespace stylecast::model
