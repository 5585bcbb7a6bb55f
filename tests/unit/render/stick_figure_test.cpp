// render_stick_figures: picture size, colours of observed and generated figures read back
// from the PNG, and the errors for bad input.
#include "stylecast/render/stick_figure.hpp"

#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "stylecast/common/error.hpp"

namespace stylecast::render {
namespace {

namespace fs = std::filesystem;

/// A PNG read back with cairo; pixel() is 0..255 per channel.
class Png {
 public:
  explicit Png(const fs::path& path) : surface_(cairo_image_surface_create_from_png(path.c_str())) {}
  ~Png() { cairo_surface_destroy(surface_); }
  Png(const Png&) = delete;
  Png& operator=(const Png&) = delete;

  bool ok() const { return cairo_surface_status(surface_) == CAIRO_STATUS_SUCCESS; }
  int width() const { return cairo_image_surface_get_width(surface_); }
  int height() const { return cairo_image_surface_get_height(surface_); }
  std::array<int, 3> pixel(double x, double y) const {
    const unsigned char* data = cairo_image_surface_get_data(surface_);
    const int stride = cairo_image_surface_get_stride(surface_);
    const auto px =
        *reinterpret_cast<const std::uint32_t*>(data + static_cast<int>(y) * stride + 4 * static_cast<int>(x));
    return {static_cast<int>((px >> 16) & 0xff), static_cast<int>((px >> 8) & 0xff), static_cast<int>(px & 0xff)};
  }

 private:
  cairo_surface_t* surface_;
};

std::array<int, 3> bytes(Rgb c) {
  return {static_cast<int>(std::lround(c.r * 255)), static_cast<int>(std::lround(c.g * 255)),
          static_cast<int>(std::lround(c.b * 255))};
}

::testing::AssertionResult colour_near(const std::array<int, 3>& got, Rgb want, int tol = 2) {
  const auto w = bytes(want);
  for (int i = 0; i < 3; ++i)
    if (std::abs(got[i] - w[i]) > tol)
      return ::testing::AssertionFailure() << "pixel (" << got[0] << ", " << got[1] << ", " << got[2] << ") is not ("
                                           << w[0] << ", " << w[1] << ", " << w[2] << ")";
  return ::testing::AssertionSuccess();
}

/// A walker along +X (cm, Y up): hips at 90 cm, a vertical spine to 150 cm, a head joint at
/// 165 cm, feet on the floor 15 cm ahead and behind.
StickMotion walker(int frames, int observed, const std::string& label = "walker") {
  StickMotion m;
  m.label = label;
  kinematics::Skeleton& sk = m.skeleton;
  sk.joint_names = {"Hips", "Spine", "Head", "LeftFoot", "RightFoot"};
  sk.parents = {-1, 0, 1, 0, 0};
  sk.offsets.assign(5, Eigen::Vector3d::Zero());
  sk.end_sites.assign(5, std::nullopt);
  sk.rotation_orders.assign(5, kinematics::EulerOrder::kZXY);
  sk.length_unit = "cm";
  m.frame_time_s = 0.1;
  m.observed_frames = observed;
  for (int f = 0; f < frames; ++f) {
    const double x = 5.0 * f;
    kinematics::JointPositions p(5, 3);
    p << x, 90, 0,  //
        x, 150, 0,  //
        x, 165, 0,  //
        x + 15, 0, 10,  //
        x - 15, 0, -10;
    m.positions.push_back(p);
  }
  return m;
}

fs::path temp_png(const std::string& name) {
  return fs::temp_directory_path() / ("stylecast_render_test_" + std::to_string(::getpid()) + "_" + name + ".png");
}

TEST(StickFigure, PictureHasTheLayoutsSizeAndColoursObservedAndGeneratedFigures) {
  const fs::path png = temp_png("colours");
  StickFigureOptions options;
  options.frames = {0, 2, 4, 6, 8};
  options.title = "test";
  const StickFigureLayout sut = render_stick_figures({walker(10, 5), walker(10, 3, "second")}, options, png);

  ASSERT_EQ(sut.cells.size(), 10u);
  Png image(png);
  ASSERT_TRUE(image.ok()) << png;
  EXPECT_EQ(image.width(), sut.width_px);
  EXPECT_EQ(image.height(), sut.height_px);
  EXPECT_GT(sut.pixels_per_metre, 0.0);
  // The tallest figure (head joint 1.65 m, disc centre 9.5 cm above it, radius 9.5 cm) is
  // figure_height_px tall.
  EXPECT_NEAR(sut.pixels_per_metre * 1.84, options.figure_height_px, 1.0);

  for (const StickFigureCell& cell : sut.cells) {
    SCOPED_TRACE("row " + std::to_string(cell.row) + " column " + std::to_string(cell.column));
    EXPECT_EQ(cell.observed, cell.row == 0 ? cell.frame < 5 : cell.frame < 3);
    const Rgb want = cell.observed ? kObservedColour : kGeneratedColour;
    const double cx = cell.x + cell.width / 2.0;
    // On the spine (1.2 m), and at the centre of the head disc (1.745 m): centre colours.
    EXPECT_TRUE(colour_near(image.pixel(cx, cell.floor_y - 1.2 * sut.pixels_per_metre), want));
    EXPECT_TRUE(colour_near(image.pixel(cx, cell.floor_y - 1.745 * sut.pixels_per_metre), want));
    // Beside the figure: background.
    EXPECT_TRUE(colour_near(image.pixel(cell.x + 2, cell.floor_y - 1.2 * sut.pixels_per_metre), kBackgroundColour));
  }
  fs::remove(png);
}

TEST(StickFigure, RootHorizontalPositionIsRemovedSoEveryFigureStandsInItsColumn) {
  // The walker moves 5 cm a frame; at frame 8 it would be 40 cm ahead. Its spine is still at
  // the centre of the cell.
  const fs::path png = temp_png("columns");
  StickFigureOptions options;
  options.frames = {0, 8};
  const StickFigureLayout sut = render_stick_figures({walker(9, -1)}, options, png);
  Png image(png);
  ASSERT_TRUE(image.ok());
  for (const StickFigureCell& cell : sut.cells)
    EXPECT_TRUE(colour_near(image.pixel(cell.x + cell.width / 2.0, cell.floor_y - 1.2 * sut.pixels_per_metre),
                            kObservedColour));
  fs::remove(png);
}

TEST(StickFigure, ZUpSkeletonsStandUpright) {
  // The same walker with Z up (Y-up (x, y, z) -> Z-up (x, -z, y)): spine and head where they were.
  StickMotion z_up = walker(6, -1, "z_up");
  z_up.skeleton.up_axis = 2;
  for (auto& p : z_up.positions) {
    const kinematics::JointPositions y_up = p;
    p.col(1) = -y_up.col(2);
    p.col(2) = y_up.col(1);
  }
  const fs::path png = temp_png("z_up");
  const StickFigureLayout sut = render_stick_figures({z_up}, {}, png);
  Png image(png);
  ASSERT_TRUE(image.ok());
  EXPECT_NEAR(sut.pixels_per_metre * 1.84, StickFigureOptions{}.figure_height_px, 1.0);
  for (const StickFigureCell& cell : sut.cells)
    EXPECT_TRUE(colour_near(image.pixel(cell.x + cell.width / 2.0, cell.floor_y - 1.2 * sut.pixels_per_metre),
                            kObservedColour));
  fs::remove(png);
}

TEST(StickFigure, DefaultFramesAreAtMostTwelveOverTheShortestMotion) {
  // 34 frames: step 3 gives 0, 3, ..., 33 (12 columns).
  const StickFigureLayout sut = stick_figure_layout({walker(100, -1), walker(34, -1)}, {});
  ASSERT_EQ(sut.cells.size(), 24u);
  EXPECT_EQ(sut.cells.front().frame, 0);
  EXPECT_EQ(sut.cells[1].frame, 3);
  EXPECT_EQ(sut.cells[11].frame, 33);
  EXPECT_EQ(stick_figure_layout({walker(35, -1)}, {}).cells.size(), 9u);  // step 4: 0..32
}

TEST(StickFigure, NoMotionsIsAClearError) {
  try {
    (void)stick_figure_layout({}, {});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "render: no motions to draw: give at least one");
  }
}

TEST(StickFigure, FrameOutOfRangeNamesTheMotion) {
  StickFigureOptions options;
  options.frames = {0, 5, 12};
  try {
    (void)stick_figure_layout({walker(20, -1), walker(10, -1, "short_take")}, options);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "short_take: frame 12 is out of range: the motion has 10 frames (0..9)");
  }
}

TEST(StickFigure, FramesThatDoNotIncreaseAreRejected) {
  StickFigureOptions options;
  options.frames = {3, 3};
  EXPECT_THROW((void)stick_figure_layout({walker(10, -1)}, options), InputError);
}

TEST(StickFigure, PositionsOfTheWrongShapeOrNotFiniteAreRejected) {
  StickMotion wrong = walker(4, -1, "wrong");
  wrong.positions[2] = kinematics::JointPositions::Zero(4, 3);
  try {
    (void)stick_figure_layout({wrong}, {});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "wrong: frame 2: 4 joint positions, the skeleton has 5 joints");
  }
  StickMotion nan = walker(4, -1, "nan");
  nan.positions[1](0, 0) = std::nan("");
  EXPECT_THROW((void)stick_figure_layout({nan}, {}), InputError);
}

TEST(StickFigure, UnwritablePngNamesThePath) {
  const fs::path png = "/nonexistent-dir-stylecast/x.png";
  try {
    (void)render_stick_figures({walker(3, -1)}, {}, png);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), png.string());
  }
}

TEST(StickFigure, PoseClipOfTheWrongWidthIsRejected) {
  kinematics::PoseClip clip;
  clip.skeleton = walker(1, -1).skeleton;
  clip.poses = kinematics::PoseSequence::Zero(3, 10);
  EXPECT_THROW((void)stick_motion(clip, "clip"), InputError);
}

TEST(StickFigure, PoseClipFramesAreForwardKinematics) {
  kinematics::PoseClip clip;
  clip.skeleton = walker(1, -1).skeleton;
  clip.skeleton.offsets = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 60, 0), Eigen::Vector3d(0, 15, 0),
                           Eigen::Vector3d(15, -90, 0), Eigen::Vector3d(-15, -90, 0)};
  clip.poses = kinematics::PoseSequence::Zero(2, kinematics::pose_dim(5));
  clip.poses(1, 1) = 90.0;  // translation joint at 90 cm
  const StickMotion sut = stick_motion(clip, "clip");
  ASSERT_EQ(sut.frame_count(), 2);
  EXPECT_NEAR(sut.positions[1](2, 1), 165.0, 1e-9);
}

TEST(BodySide, FromCommonJointNames) {
  EXPECT_EQ(body_side("LeftUpLeg"), BodySide::kLeft);
  EXPECT_EQ(body_side("UpperArm_L"), BodySide::kLeft);
  EXPECT_EQ(body_side("L_Wrist_End"), BodySide::kLeft);
  EXPECT_EQ(body_side("mixamorig:LeftHand"), BodySide::kLeft);
  EXPECT_EQ(body_side("RightToeBase_Site"), BodySide::kRight);
  EXPECT_EQ(body_side("Foot_R"), BodySide::kRight);
  EXPECT_EQ(body_side("RHand"), BodySide::kRight);
  EXPECT_EQ(body_side("Hips"), BodySide::kCentre);
  EXPECT_EQ(body_side("LowerBack"), BodySide::kCentre);
  EXPECT_EQ(body_side("Head"), BodySide::kCentre);
}

TEST(BodySide, ShadesAreLighterOnTheLeftAndDarkerOnTheRight) {
  const Rgb left = side_shade(kObservedColour, BodySide::kLeft);
  const Rgb right = side_shade(kObservedColour, BodySide::kRight);
  EXPECT_GT(left.r + left.g + left.b, kObservedColour.r + kObservedColour.g + kObservedColour.b);
  EXPECT_LT(right.r + right.g + right.b, kObservedColour.r + kObservedColour.g + kObservedColour.b);
}

}  // namespace
}  // namespace stylecast::render
