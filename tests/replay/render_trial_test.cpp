// eti render's library side: a log to PNG frames (same log + options = the same bytes), to a video the OpenCV
// reader decodes with the right frame count, a contact sheet, frame timing, the anatomy rebuilt from a real scene
// text (the scope aimed at the glottis sees the glottis colour at the centre), and bad options as errors.
#include "eti/replay/render_trial.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "eti/airway/anatomy.hpp"
#include "eti/airway/instruments.hpp"
#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/replay/logged_trial.hpp"
#include "eti/schema/scene.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

RenderOptions small_options(const fs::path& output) {
  RenderOptions options;
  options.width = 96;
  options.height = 72;
  options.fps = 10;
  options.output = output;
  options.backend = GlBackend::osmesa;
  return options;
}

TEST(RenderTrial, FrameTimesAndSizes) {
  EXPECT_EQ(output_frame_times(0, 1, 10).size(), 11u);
  EXPECT_EQ(output_frame_times(0.5, 0.5, 30).size(), 1u);
  EXPECT_NEAR(output_frame_times(0, 2, 3).back(), 2.0, 1e-12);
  EXPECT_THROW(output_frame_times(1, 0, 10), Error);
  EXPECT_THROW(output_frame_times(0, 1, 0), Error);
  EXPECT_EQ(parse_image_size("640x480"), std::make_pair(640, 480));
  EXPECT_THROW(parse_image_size("640"), Error);
  EXPECT_THROW(parse_image_size("8x8"), Error);
  EXPECT_THROW(parse_image_size("64x48x"), Error);
}

TEST(RenderTrial, SameLogAndOptionsGiveTheSameFrames) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "trial.h5");
  RenderOptions options = small_options(dir / "a");
  options.from_s = 0.5;
  options.to_s = 1.0;
  const RenderReport first = render_trial(dir / "trial.h5", options);
  EXPECT_EQ(first.frames, 6);
  EXPECT_EQ(first.codec, "png");
  EXPECT_NE(first.note.find("anatomy not drawn"), std::string::npos)
      << first.note;  // the minimal scene text of test logs
  options.output = dir / "b";
  render_trial(dir / "trial.h5", options);
  for (int k = 0; k < 6; ++k) {
    const std::string name = fmt::format("frame_{:06d}.png", k);
    ASSERT_TRUE(fs::exists(dir / "a" / name)) << name;
    EXPECT_EQ(file_bytes(dir / "a" / name), file_bytes(dir / "b" / name)) << name;
  }
  EXPECT_FALSE(fs::exists(dir / "a" / "frame_000006.png"));
  // Frames differ over time (the timer and probes change).
  EXPECT_NE(file_bytes(dir / "a" / "frame_000000.png"), file_bytes(dir / "a" / "frame_000005.png"));
}

TEST(RenderTrial, VideoDecodesWithEveryFrameAndAContactSheet) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "trial.h5");
  RenderOptions options = small_options(dir / "out.mp4");
  options.width = 128;
  options.height = 96;
  options.contact_sheet = true;
  const RenderReport report = render_trial(dir / "trial.h5", options);
  EXPECT_EQ(report.frames, 20);  // 0 .. 1.983 s at 10 fps
  EXPECT_TRUE(report.codec == "avc1" || report.codec == "mp4v") << report.codec;
  cv::VideoCapture capture((dir / "out.mp4").string());
  ASSERT_TRUE(capture.isOpened());
  int decoded = 0;
  cv::Mat frame;
  while (capture.read(frame)) {
    EXPECT_EQ(frame.cols, 128);
    ++decoded;
  }
  EXPECT_EQ(decoded, 20);
  ASSERT_TRUE(report.contact_sheet);
  const cv::Mat sheet = cv::imread(report.contact_sheet->string());
  EXPECT_EQ(sheet.cols, 4 * 64);
  EXPECT_EQ(sheet.rows, 3 * 48);
  for (const auto& entry : fs::directory_iterator(dir.path()))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
}

TEST(RenderTrial, BadInputIsAnError) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "trial.h5");
  RenderOptions options = small_options(dir / "frames");
  options.from_s = -1;
  EXPECT_THROW(render_trial(dir / "trial.h5", options), Error);
  options.from_s.reset();
  options.camera = "1,2";
  EXPECT_THROW(render_trial(dir / "trial.h5", options), Error);
  EXPECT_THROW(render_trial(dir / "missing.h5", small_options(dir / "f")), Error);
  std::ofstream(dir / "junk.h5") << "not hdf5";
  EXPECT_THROW(render_trial(dir / "junk.h5", small_options(dir / "f")), Error);
}

// The tip camera 12 mm up the laryngeal axis from the glottis surface point nearest the glottis centre, looking
// at that point.
geometry::Pose glottis_view_tip(const airway::Anatomy& anatomy) {
  const airway::Landmarks& marks = anatomy.landmarks;
  Eigen::Vector3d target = marks.glottis_center_m;
  double best = 1e9;
  for (const Eigen::Vector3d& v : anatomy.part(airway::Part::glottis).mesh.vertices)
    if ((v - marks.glottis_center_m).norm() < best) best = (v - marks.glottis_center_m).norm(), target = v;
  Eigen::Vector3d up = marks.laryngeal_axis.direction.normalized();
  if (up.dot(marks.mouth_entry_m - marks.glottis_center_m) < 0) up = -up;  // toward the mouth
  geometry::Pose tip;
  tip.position = target + 0.012 * up;
  tip.orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), -up);
  return tip;
}

// Rewrites the minimal log's scene text with the built-in term scene and holds the laryngoscope where its tip
// camera is glottis_view_tip.
void make_anatomy_log(const fs::path& path, const airway::Anatomy& anatomy) {
  test::write_minimal_trial_log(path);
  const h5::Handle file = h5::open_file_write(path);
  for (const char* name : {"scene/text", "frames/instruments/laryngoscope/kinematic_position_m",
                           "frames/instruments/laryngoscope/kinematic_orientation_wxyz"})
    H5Ldelete(file.get(), name, H5P_DEFAULT);
  h5::write_string_dataset(file.get(), "scene/text", schema::builtin_scene_text("term-default"));
  const airway::LaryngoscopeGeometry scope = airway::laryngoscope_geometry(airway::BladeSize::miller_1);
  const geometry::Pose tip = glottis_view_tip(anatomy);
  const geometry::Pose scope_pose = tip * scope.tip_camera.inverse();
  const size_t frames = 120;
  std::vector<double> position, orientation;
  for (size_t i = 0; i < frames; ++i) {
    position.insert(position.end(), {scope_pose.position.x(), scope_pose.position.y(), scope_pose.position.z()});
    const Eigen::Quaterniond& q = scope_pose.orientation;
    orientation.insert(orientation.end(), {q.w(), q.x(), q.y(), q.z()});
  }
  h5::write_dataset(file.get(), "frames/instruments/laryngoscope/kinematic_position_m", position, {frames, 3}, "m");
  h5::write_dataset(file.get(), "frames/instruments/laryngoscope/kinematic_orientation_wxyz", orientation, {frames, 4},
                    "1");
}

TEST(RenderTrial, AnatomyFromTheLoggedSceneAndTheScopeSeesTheGlottis) {
  const airway::Anatomy anatomy = airway::build_anatomy(airway::anatomy_parameters(airway::PatientPreset::term), 0.002);
  test::TempDir dir;
  make_anatomy_log(dir / "trial.h5", anatomy);
  RenderOptions options = small_options(dir / "scope");
  options.view = ViewKind::scope;
  options.overlays = parse_overlay_toggles("none");
  options.from_s = options.to_s = 1.0;
  const RenderReport report = render_trial(dir / "trial.h5", options);
  EXPECT_TRUE(report.note.empty()) << report.note;
  const cv::Mat image = cv::imread((dir / "scope" / "frame_000000.png").string());
  ASSERT_FALSE(image.empty());
  const cv::Vec3b centre = image.at<cv::Vec3b>(36, 48);  // BGR
  // Glottis diffuse (0.92, 0.85, 0.75) vs the surrounding tissue (0.8, 0.55, 0.48): green / red tells them apart.
  EXPECT_GT(double(centre[1]) / std::max<int>(1, centre[2]), std::pow(0.85 / 0.92, 1 / 2.2) - 0.04)
      << int(centre[2]) << "," << int(centre[1]) << "," << int(centre[0]);
  EXPECT_GT(centre[2], 40);
  EXPECT_LT(anatomy.lumen_signed_distance(glottis_view_tip(anatomy).position), 0.0)
      << "the tip camera is not in the open airway";
}
}  // namespace
}  // namespace eti::render
