// weights.bin (model/parameters.hpp): written by MotionModel::save beside weights.pt, read by
// the node without libtorch. What it reads equals libtorch's parameters, and every kind of
// damage is an InputError naming the file and what is wrong.
#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "synthetic_training.hpp"

namespace stylecast::model {
namespace {

namespace fs = std::filesystem;

std::string read_bytes(const fs::path& p) {
  std::ifstream is(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
}
void write_bytes(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

/// Recomputes the trailer's CRC-32, so that a deliberate change reaches the checks behind it.
void fix_crc(std::string& bytes) {
  const std::size_t body = bytes.size() - 12;
  const auto crc = static_cast<std::uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(body)));
  for (int i = 0; i < 4; ++i) bytes[body + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
}

std::string error_of(const fs::path& dir) {
  try {
    (void)load_model_parameters(dir);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

class WeightsFile : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = std::make_unique<MotionModel>(test::small_info(true), 7);
    model_->save(dir_.path());
    bin_ = dir_.path() / "weights.bin";
    bytes_ = read_bytes(bin_);
  }
  test::TempDir dir_;
  std::unique_ptr<MotionModel> model_;
  fs::path bin_;
  std::string bytes_;
};

TEST_F(WeightsFile, SaveWritesItAndItReadsBackEqualToLibtorchsParameters) {
  const ModelParameters read = load_model_parameters(dir_.path());
  const ParameterMap want = model_->parameters();
  ASSERT_EQ(read.parameters.size(), want.size());
  for (const auto& [name, value] : want) {
    ASSERT_TRUE(read.parameters.count(name)) << name;
    EXPECT_EQ(read.parameters.at(name), value) << name;
  }
  EXPECT_EQ(read.info.config.hidden, model_->info().config.hidden);
  EXPECT_EQ(parameter_shapes(read.info).size(), want.size());
}

TEST_F(WeightsFile, DamageIsAnInputErrorNamingTheFileAndTheFault) {
  struct Case {
    std::string what, expected;
    std::string bytes;
  };
  std::string flipped = bytes_;
  flipped[bytes_.size() / 2] ^= 0x10;
  std::string version = bytes_;
  version[8] = 2;
  fix_crc(version);
  ParameterMap with_nan = model_->parameters();
  with_nan.begin()->second(0, 0) = std::numeric_limits<float>::quiet_NaN();
  write_weights_file(bin_, with_nan, parameter_shapes(model_->info()));
  const std::string nan = read_bytes(bin_);
  const Case cases[] = {
      {"empty", "not a stylecast weights file", ""},
      {"not ours", "not a stylecast weights file", std::string(64, 'x')},
      {"truncated", "truncated weights file", bytes_.substr(0, bytes_.size() / 2)},
      {"a bit flipped", "CRC-32 mismatch", flipped},
      {"another version", "weights file version 2", version},
      {"a NaN", "is not finite", nan},
  };
  for (const auto& c : cases) {
    write_bytes(bin_, c.bytes);
    const std::string err = error_of(dir_.path());
    EXPECT_NE(err.find(bin_.string()), std::string::npos) << c.what << ": " << err;
    EXPECT_NE(err.find(c.expected), std::string::npos) << c.what << ": " << err;
  }
}

TEST_F(WeightsFile, ShapesAndNamesMustBeWhatModelJsonImplies) {
  // The same tensors, checked against a model.json with a wider hidden layer.
  ModelInfo wider = model_->info();
  wider.config.hidden += 1;
  try {
    (void)read_weights_file(bin_, parameter_shapes(wider));
    FAIL() << "a shape mismatch was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("model.json implies"), std::string::npos) << e.what();
  }
  // One tensor fewer in the file than model.json implies, and one it does not know.
  auto shapes = parameter_shapes(model_->info());
  auto params = model_->parameters();
  const auto dropped = shapes.back();
  shapes.pop_back();
  write_weights_file(bin_, params, shapes);
  EXPECT_NE(error_of(dir_.path()).find("missing parameter " + dropped.name), std::string::npos) << error_of(dir_.path());
  shapes.push_back(dropped);
  shapes.push_back({"policy.extra.weight", 2, 2, 2});
  params["policy.extra.weight"] = Eigen::MatrixXf::Zero(2, 2);
  write_weights_file(bin_, params, shapes);
  EXPECT_NE(error_of(dir_.path()).find("unexpected parameter policy.extra.weight"), std::string::npos)
      << error_of(dir_.path());
}

TEST_F(WeightsFile, ADirectoryWithWeightsPtAloneNamesTheExportCommand) {
  fs::remove(bin_);
  const std::string err = error_of(dir_.path());
  EXPECT_NE(err.find("stylecast model export"), std::string::npos) << err;
  // MotionModel (libtorch) still reads the directory.
  EXPECT_NO_THROW((void)MotionModel::load(dir_.path()));
}

}  // namespace
}  // namespace stylecast::model
