// Data-parallel training (train/data_parallel.hpp): two ranks on loopback, each learning from
// half of every batch, end with the weights one rank learns from the whole batch.
#include <gtest/gtest.h>

#include <iostream>
#include <thread>

#include "free_port.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/model/parameters.hpp"
#include "stylecast/train/trainer.hpp"
#include "synthetic_training.hpp"

namespace stylecast::train {
namespace {

using namespace test;

double max_weight_difference(const model::MotionModel& a, const model::MotionModel& b) {
  const auto pa = a.parameters(), pb = b.parameters();
  double worst = 0;
  for (const auto& [name, value] : pa) {
    const auto& other = pb.at(name);
    worst = std::max(worst, static_cast<double>((value - other).cwiseAbs().maxCoeff()));
  }
  return worst;
}

TEST(DataParallel, TwoRanksWithHalfTheBatchEachEndWithTheWeightsOfOneRankWithTheWhole) {
  // lambda_info 0: L_BC and KL are means of per-sample terms, so half batches on two ranks
  // average to the whole batch. (L_info and L_style pair each sample with another of the
  // same batch, b.roll: on N ranks, with another of the same slice.)
  const auto data = synthetic_data();
  const fs::path one = fresh_dir("dp_one"), r0 = fresh_dir("dp_rank0"), r1 = fresh_dir("dp_rank1");
  constexpr int kSteps = 12;
  constexpr double kLambdaInfo = 0.0;
  train(tiny_config(one, kSteps, kLambdaInfo), data, one / "model");

  TrainOptions o0, o1;
  o0.distributed.world_size = o1.distributed.world_size = 2;
  o1.distributed.rank = 1;
  o0.distributed.master = o1.distributed.master = "127.0.0.1:" + std::to_string(free_tcp_port());
  o0.distributed.timeout = o1.distributed.timeout = std::chrono::seconds(30);
  TrainResult result0, result1;
  std::thread rank1([&] { result1 = train(tiny_config(r1, kSteps, kLambdaInfo), data, r1 / "model", o1); });
  result0 = train(tiny_config(r0, kSteps, kLambdaInfo), data, r0 / "model", o0);
  rank1.join();
  EXPECT_EQ(result0.steps_done, kSteps);
  EXPECT_EQ(result1.steps_done, kSteps);
  EXPECT_GT(result0.gradient_bytes_per_step, 1000u);

  const auto single = model::MotionModel::load(one / "checkpoint" / "model");
  const auto parallel = model::MotionModel::load(r0 / "checkpoint" / "model");
  const double difference = max_weight_difference(single, parallel);
  std::cout << "largest weight difference, 2 ranks vs 1: " << difference << "\n";
  EXPECT_LE(difference, 1e-5);
  // The weights did move: the comparison is not of two untrained models.
  EXPECT_GT(max_weight_difference(single, model::MotionModel(single.info(), 1)), 1e-3);
  // Only rank 0 writes.
  EXPECT_TRUE(fs::exists(r0 / "model" / "model.json"));
  EXPECT_FALSE(fs::exists(r1 / "model"));
}

TEST(DataParallel, ARankAloneStopsWithAnErrorNamingTheMaster) {
  TrainOptions o;
  o.distributed.world_size = 2;
  o.distributed.master = "127.0.0.1:" + std::to_string(free_tcp_port());
  o.distributed.timeout = std::chrono::seconds(2);
  const fs::path dir = fresh_dir("dp_alone");
  try {
    train(tiny_config(dir, 4, 0.5), synthetic_data(), dir / "model", o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), o.distributed.master);
    EXPECT_NE(e.message().find("could not join"), std::string::npos) << e.what();
  }
}

TEST(DataParallel, ARankOutsideTheWorldIsRefused) {
  TrainOptions o;
  o.distributed.world_size = 2;
  o.distributed.rank = 2;
  const fs::path dir = fresh_dir("dp_rank2");
  EXPECT_THROW(train(tiny_config(dir, 4, 0.5), synthetic_data(), dir / "model", o), InputError);
}

}  // namespace
}  // namespace stylecast::train
