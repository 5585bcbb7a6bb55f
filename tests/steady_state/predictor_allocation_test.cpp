// The node's compute path allocates nothing in its steady state (issue 19): every heap
// allocation of this thread is counted by a malloc of this executable's own (it forwards to
// glibc's), and a tick's observe + rollout_batch of the Eigen predictor must make none once the
// subjects' states and the predictor's workspace exist. A page of memory mapped per tick, or a
// lock inside malloc shared with other threads, is the jitter a robot's control loop feels.
//
// Its own executable: replacing malloc is process-wide, and it is not built under a sanitizer,
// whose allocator cannot be replaced.
#include <gtest/gtest.h>
#include <malloc.h>

#include <cerrno>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <vector>

#include "stylecast/model/parameters.hpp"
#include "stylecast/runtime/eigen_policy.hpp"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}

namespace {
thread_local bool g_counting = false;
thread_local long g_allocations = 0;
inline void count() {
  if (g_counting) ++g_allocations;
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  count();
  *out = __libc_memalign(alignment, n);
  return *out ? 0 : ENOMEM;
}
void free(void* p) { __libc_free(p); }
}

namespace stylecast::runtime {
namespace {

namespace fs = std::filesystem;

/// Allocations made on this thread while it runs `work`.
template <typename F>
long allocations_in(F&& work) {
  g_allocations = 0;
  g_counting = true;
  work();
  g_counting = false;
  return g_allocations;
}

/// A moving pose for frame f of subject s: the root walks and turns, every joint swings.
Eigen::VectorXd pose_at(const model::ModelInfo& info, int subject, int f) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(info.pose_dim());
  const double t = f / 30.0 + 0.37 * subject;
  p[0] = 40.0 * t;
  p[1] = 90.0 + 2.0 * std::sin(6.0 * t);
  p[2] = 10.0 * std::sin(0.5 * t);
  for (Eigen::Index i = 3; i < p.size(); ++i) p[i] = 0.3 * std::sin(2.0 * t + 0.1 * static_cast<double>(i));
  return p;
}

struct Case {
  const char* model;
  bool encoder_runs_on;
  int subjects;
};

void expect_allocation_free_ticks(const Case& c) {
  SCOPED_TRACE(std::string(c.model) + (c.encoder_runs_on ? ", encoder running on" : ", history re-encoded") + ", " +
               std::to_string(c.subjects) + " subject(s)");
  model::ModelParameters params = model::load_model_parameters(fs::path(STYLECAST_SOURCE_DIR) / "models" / c.model);
  params.info.config.history_max = c.encoder_runs_on ? 2 * params.info.config.history : 0;
  ASSERT_EQ(params.info.config.encoder_runs_on(), c.encoder_runs_on);
  const auto predictor = make_eigen_predictor(params, c.model, 1);
  const int m = predictor->window();
  std::vector<std::unique_ptr<PredictorState>> owned;
  std::vector<const PredictorState*> states;
  std::vector<Eigen::VectorXf> latents;
  std::vector<const Eigen::VectorXf*> styles;
  for (int s = 0; s < c.subjects; ++s) {
    owned.push_back(predictor->new_state());
    states.push_back(owned.back().get());
    latents.push_back(Eigen::VectorXf::Constant(predictor->latent(), 0.1f * static_cast<float>(s)));
  }
  for (const auto& b : latents) styles.push_back(&b);
  const int warm_up = predictor->history() + 5, ticks = 20;
  std::vector<std::vector<Eigen::VectorXd>> poses(c.subjects);  // made before anything is counted
  for (int s = 0; s < c.subjects; ++s)
    for (int f = 0; f < warm_up + ticks; ++f) poses[s].push_back(pose_at(params.info, s, f));
  std::vector<PoseSequence> windows;
  int f = 0;
  auto tick = [&] {  // one frame of every subject, then every subject's next 2 windows (the feedback too)
    for (int s = 0; s < c.subjects; ++s) predictor->observe(*owned[s], poses[s][f]);
    ++f;
    predictor->rollout_batch(states, styles, 2 * m, windows);
  };
  for (int i = 0; i < warm_up; ++i) tick();  // full histories, the workspace sized
  const PoseSequence before = windows.back();
  const long allocations = allocations_in([&] {
    for (int i = 0; i < ticks; ++i) tick();
  });
  EXPECT_EQ(allocations, 0) << "heap allocations in 20 steady-state ticks";
  ASSERT_EQ(windows.size(), static_cast<std::size_t>(c.subjects));
  EXPECT_EQ(windows.back().rows(), 2 * m);
  EXPECT_TRUE(windows.back().allFinite());
  EXPECT_GT((windows.back() - before).norm(), 0.0) << "the windows moved on with the frames";
  // The counter sees this thread's allocations: a window the predictor hands back fresh counts.
  EXPECT_GT(allocations_in([&] {
              std::vector<PoseSequence> fresh;
              predictor->rollout_batch(states, styles, 2 * m, fresh);
            }),
            0);
}

TEST(SteadyState, TheEigenPredictorAllocatesNothingPerTick) {
  // One BLAS thread, as the node runs by default: OpenBLAS's threaded sgemm allocates its job
  // list on every call (libopenblas 0.3.21), which --threads 2 accepts.
  set_blas_threads(1);
  for (const Case& c : {Case{"bandai-locomotion", false, 1}, Case{"bandai-locomotion", false, 3},
                        Case{"bandai-locomotion", true, 3}, Case{"h36m", false, 2}})
    expect_allocation_free_ticks(c);
}

}  // namespace
}  // namespace stylecast::runtime
