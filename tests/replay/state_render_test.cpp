// Views drawn from simulator states (TrialScene with a StateSource): at the initial state the skinned tissue
// reproduces the rest anatomy; an opened jaw changes the picture in the mouth and little elsewhere; the ETT is drawn
// along its particles (a bent tube's pixels follow the bend, not the chord); saliva particles appear when active.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/replay/render_trial.hpp"
#include "eti/replay/state_meshes.hpp"
#include "eti/replay/trial_scene.hpp"
#include "eti/schema/scene.hpp"
#include "eti/sim/step.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
constexpr int kWidth = 160, kHeight = 120;

class FixedStates : public StateSource {
 public:
  std::vector<sim::State> states;
  const sim::State& state_at(size_t frame) override { return states.at(frame); }
};

std::string scene_text(bool saliva) {
  std::string text(schema::builtin_scene_text("term-coarse"));
  if (saliva) {
    const std::string off = "\"saliva\": false";
    const size_t at = text.find(off);
    EXPECT_NE(at, std::string::npos);
    text.replace(at, off.size(), "\"saliva\": true");
  }
  return text;
}

LoggedTrial trial_of(const std::string& text, size_t frames) {
  LoggedTrial trial;
  trial.scene_text = text;
  trial.dt_s = 1.0 / 60;
  for (size_t i = 0; i < frames; ++i) trial.time_s.push_back(i * trial.dt_s);
  return trial;
}

Eigen::AlignedBox3d anatomy_box(const airway::AirwayScene& scene) {
  Eigen::AlignedBox3d box;
  for (const airway::AnatomyPart& part : scene.anatomy.parts)
    for (const Eigen::Vector3d& v : part.mesh.vertices) box.extend(v);
  return box;
}

// A spot in front of the head (cranial, +x), clear of the anatomy, and a free camera looking at it from +y: nothing
// of the patient lies behind it in the picture's middle.
Eigen::Vector3d clear_spot(const airway::AirwayScene& scene) {
  const Eigen::AlignedBox3d box = anatomy_box(scene);
  return Eigen::Vector3d(box.max().x() + 0.06, box.center().y(), box.center().z());
}
ViewSettings looking_at(const TrialScene& trial_scene, const Eigen::Vector3d& target) {
  ViewSettings settings = trial_scene.default_settings();
  settings.orbit.target_m = target;
  settings.orbit.azimuth_deg = 90;
  settings.orbit.elevation_deg = 0;
  settings.orbit.distance_m = 0.25;
  return settings;
}

int brightness(const Image& image, const Eigen::Vector2d& pixel) {
  const int x = std::clamp(static_cast<int>(std::lround(pixel.x())), 0, image.width - 1);
  const int y = std::clamp(static_cast<int>(std::lround(pixel.y())), 0, image.height - 1);
  const std::uint8_t* p = image.pixel(x, y);
  return p[0] + p[1] + p[2];
}

// Pixels of `a` and `b` inside [x0, x1) x [y0, y1) whose channels differ by more than `tolerance` (of 255).
double changed_fraction(const Image& a, const Image& b, int x0, int y0, int x1, int y1, int tolerance) {
  x0 = std::max(0, x0), y0 = std::max(0, y0), x1 = std::min(a.width, x1), y1 = std::min(a.height, y1);
  int changed = 0, total = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x, ++total)
      for (int c = 0; c < 3; ++c)
        if (std::abs(a.pixel(x, y)[c] - b.pixel(x, y)[c]) > tolerance) {
          ++changed;
          break;
        }
  return total ? double(changed) / total : 0.0;
}

TEST(StateRender, OpenedJawChangesTheMouthAndTheRestStateReproducesTheRestAnatomy) {
  const std::string text = scene_text(false);
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(text, "term-coarse"));
  FixedStates states;
  states.states.push_back(sim::initial_state(scene.model));
  sim::State open = states.states.front();
  airway::Controls controls;
  controls.jaw_opening_rad = 0.45;  // 26 degrees, inside the scene's 35
  for (int i = 0; i < 20; ++i) sim::step(scene.model, open, airway::make_step_inputs(scene, open, controls, {}));
  ASSERT_TRUE(open.ok()) << open.failure;
  states.states.push_back(std::move(open));
  const LoggedTrial trial = trial_of(text, 2);

  auto context = create_offscreen_context(GlBackend::automatic);
  Renderer renderer(*context, kWidth, kHeight);
  const TrialScene from_state(trial, renderer, 0.003, &states);
  ASSERT_TRUE(from_state.draws_state()) << from_state.anatomy_note();
  const ViewSettings settings = from_state.default_settings();
  const auto panes = draw_view(renderer, from_state.frame_scene(0), ViewKind::xsec, settings);
  const Image rest_state = renderer.read_pixels();
  draw_view(renderer, from_state.frame_scene(1), ViewKind::xsec, settings);
  const Image jaw_open = renderer.read_pixels();

  Renderer log_renderer(*context, kWidth, kHeight);
  const TrialScene from_log(trial, log_renderer, 0.003);
  EXPECT_FALSE(from_log.draws_state());
  draw_view(log_renderer, from_log.frame_scene(0), ViewKind::xsec, settings);
  const Image rest_log = log_renderer.read_pixels();
  // Skinned at the initial state, every vertex is at rest: the pictures agree (the ETT, parked at the initial state
  // and not logged, is the only thing added).
  EXPECT_LT(changed_fraction(rest_state, rest_log, 0, 0, kWidth, kHeight, 8), 0.02);

  const auto mouth =
      project_to_pixel(panes.front().camera, panes.front().viewport, scene.anatomy.landmarks.mouth_entry_m);
  ASSERT_TRUE(mouth.has_value());
  const int mx = static_cast<int>(mouth->x()), my = static_cast<int>(mouth->y());
  const double mouth_changed = changed_fraction(rest_state, jaw_open, mx - 15, my - 5, mx + 15, my + 25, 25);
  const auto glottis =
      project_to_pixel(panes.front().camera, panes.front().viewport, scene.anatomy.landmarks.glottis_center_m);
  ASSERT_TRUE(glottis.has_value());
  EXPECT_GT(mouth_changed, 0.15) << "mouth at " << mx << "," << my;
  // The back of the picture (the corner away from the mouth) does not move with the jaw.
  const int far_x = mx < kWidth / 2 ? kWidth - 30 : 0, far_y = my < kHeight / 2 ? kHeight - 30 : 0;
  EXPECT_LT(changed_fraction(rest_state, jaw_open, far_x, far_y, far_x + 30, far_y + 30, 25), 0.5 * mouth_changed);
}

TEST(StateRender, TheEttFollowsItsParticlesAlongABend) {
  const std::string text = scene_text(false);
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(text, "term-coarse"));
  ASSERT_TRUE(scene.ett.has_value());
  const airway::ParticleRange ett = scene.bodies.ett;
  ASSERT_GE(ett.count, 30);
  const int rings = ett.count / 3;
  FixedStates states;
  sim::State bent = sim::initial_state(scene.model);
  // The tube on an arc of radius 5 cm in the x-z plane, bulging cranially (+x): from -1.2 to +1.2 rad.
  const Eigen::Vector3d centre = clear_spot(scene);
  const double arc_radius_m = 0.05, half_angle = 1.2;
  auto on_arc = [&](double angle) -> Eigen::Vector3d {
    return centre + arc_radius_m * Eigen::Vector3d(std::cos(angle), 0, std::sin(angle));
  };
  for (int r = 0; r < rings; ++r) {
    const double angle = -half_angle + 2 * half_angle * r / (rings - 1);
    const Eigen::Vector3d outward(std::cos(angle), 0, std::sin(angle));
    for (int k = 0; k < 3; ++k) {
      const double a = 2 * M_PI * k / 3;
      bent.positions_m[static_cast<size_t>(ett.first + 3 * r + k)] =
          on_arc(angle) + 0.001 * (std::cos(a) * Eigen::Vector3d::UnitY() + std::sin(a) * outward);
    }
  }
  const std::vector<Eigen::Vector3d> line = ett_centreline(scene, bent);
  ASSERT_EQ(line.size(), static_cast<size_t>(rings));
  EXPECT_NEAR((line.front() - on_arc(-half_angle)).norm(), 0.0, 1e-12);
  states.states.push_back(std::move(bent));

  const LoggedTrial trial = trial_of(text, 1);
  auto context = create_offscreen_context(GlBackend::automatic);
  Renderer renderer(*context, kWidth, kHeight);
  const TrialScene trial_scene(trial, renderer, 0.003, &states);
  const auto panes = draw_view(renderer, trial_scene.frame_scene(0), ViewKind::free, looking_at(trial_scene, centre));
  const Image image = renderer.read_pixels();
  const Camera& camera = panes.front().camera;
  const Viewport& viewport = panes.front().viewport;
  // Along the arc: the tube's light colour; the chord's midpoint (where a straight tube would run): the background.
  for (double angle : {-0.9, -0.5, 0.0, 0.5, 0.9}) {
    const auto pixel = project_to_pixel(camera, viewport, on_arc(angle));
    ASSERT_TRUE(pixel.has_value());
    EXPECT_GT(brightness(image, *pixel), 300) << "arc angle " << angle << " at " << pixel->transpose();
  }
  const auto chord = project_to_pixel(camera, viewport, 0.5 * (on_arc(-half_angle) + on_arc(half_angle)));
  ASSERT_TRUE(chord.has_value());
  EXPECT_LT(brightness(image, *chord), 150);
}

TEST(StateRender, SalivaParticlesAppearWhenActive) {
  const std::string text = scene_text(true);
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(text, "term-coarse+saliva"));
  const airway::ParticleRange saliva = scene.bodies.saliva;
  ASSERT_GE(saliva.count, 27);
  FixedStates states;
  sim::State none = sim::initial_state(scene.model);
  for (std::int32_t p = saliva.first; p < saliva.end(); ++p) none.particle_active[static_cast<size_t>(p)] = 0;
  sim::State some = none;
  // 27 drops on a 3x3x3 lattice at the clear spot.
  const Eigen::Vector3d centre = clear_spot(scene);
  const double spacing_m = 2 * scene.model.settings.particle_radius_m;
  for (int i = 0; i < 27; ++i) {
    const auto p = static_cast<size_t>(saliva.first + i);
    some.particle_active[p] = 1;
    some.positions_m[p] = centre + spacing_m * Eigen::Vector3d(i % 3 - 1, (i / 3) % 3 - 1, i / 9 - 1);
  }
  size_t active = 0;
  const geometry::MeshData spheres = saliva_spheres_mesh(scene, some, 0.001, active);
  EXPECT_EQ(active, 27u);
  EXPECT_EQ(spheres.triangles.size(), 20u * static_cast<size_t>(saliva.count));
  states.states = {none, some};

  const LoggedTrial trial = trial_of(text, 2);
  auto context = create_offscreen_context(GlBackend::automatic);
  Renderer renderer(*context, kWidth, kHeight);
  const TrialScene trial_scene(trial, renderer, 0.003, &states);
  ViewSettings settings = looking_at(trial_scene, centre);
  settings.orbit.distance_m = 0.08;
  auto saliva_pixels = [&](size_t frame) {
    draw_view(renderer, trial_scene.frame_scene(frame), ViewKind::free, settings);
    const Image image = renderer.read_pixels();
    int count = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const std::uint8_t* p = image.pixel(x, y);
        count += p[2] > 100 && p[2] > p[0] + 30 ? 1 : 0;  // the watery blue; tissue is red, the background dark
      }
    return count;
  };
  EXPECT_EQ(saliva_pixels(0), 0);
  EXPECT_GT(saliva_pixels(1), 40);
}

TEST(StateRender, AStateOfAnotherSceneIsAnError) {
  const std::string text = scene_text(false);
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(text, "term-coarse"));
  FixedStates states;
  states.states.push_back(sim::initial_state(scene.model));
  states.states.front().positions_m.pop_back();
  const LoggedTrial trial = trial_of(text, 1);
  auto context = create_offscreen_context(GlBackend::automatic);
  Renderer renderer(*context, kWidth, kHeight);
  const TrialScene trial_scene(trial, renderer, 0.003, &states);
  EXPECT_THROW(trial_scene.frame_scene(0), Error);
}
// One state for every frame.
class SameState : public StateSource {
 public:
  explicit SameState(sim::State state) : state_(std::move(state)) {}
  const sim::State& state_at(size_t) override { return state_; }

 private:
  sim::State state_;
};

TEST(StateRender, RenderTrialOpensTheSourceOnlyForADrawableAnatomy) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "minimal.h5");
  int opened = 0;
  const std::string text = scene_text(false);
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(text, "term-coarse"));
  sim::State open = sim::initial_state(scene.model);
  airway::Controls controls;
  controls.jaw_opening_rad = 0.45;
  for (int i = 0; i < 20; ++i) sim::step(scene.model, open, airway::make_step_inputs(scene, open, controls, {}));
  RenderOptions options;
  options.width = 160;
  options.height = 120;
  options.view = ViewKind::xsec;
  options.overlays = parse_overlay_toggles("none");
  options.from_s = options.to_s = 1.0;
  options.mesh_cell_m = 0.003;
  options.states = [&](const std::filesystem::path&) -> std::unique_ptr<StateSource> {
    ++opened;
    return std::make_unique<SameState>(open);
  };
  options.output = dir / "minimal";
  render_trial(dir / "minimal.h5", options);
  EXPECT_EQ(opened, 0) << "a log whose anatomy is not drawn was re-simulated";

  // The minimal log with the term-coarse scene text: the source opens once and its state is what is drawn.
  test::write_minimal_trial_log(dir / "coarse.h5");
  {
    const h5::Handle file = h5::open_file_write(dir / "coarse.h5");
    H5Ldelete(file.get(), "scene/text", H5P_DEFAULT);
    h5::write_string_dataset(file.get(), "scene/text", text);
  }
  options.output = dir / "state";
  render_trial(dir / "coarse.h5", options);
  EXPECT_EQ(opened, 1);
  RenderOptions log_only = options;
  log_only.states = nullptr;
  log_only.output = dir / "log";
  render_trial(dir / "coarse.h5", log_only);
  const cv::Mat drawn = cv::imread((dir / "state" / "frame_000000.png").string());
  const cv::Mat from_log = cv::imread((dir / "log" / "frame_000000.png").string());
  ASSERT_FALSE(drawn.empty());
  ASSERT_EQ(drawn.size, from_log.size);
  cv::Mat difference;
  cv::absdiff(drawn, from_log, difference);
  int changed = 0;
  for (int y = 0; y < difference.rows; ++y)
    for (int x = 0; x < difference.cols; ++x) {
      const cv::Vec3b d = difference.at<cv::Vec3b>(y, x);
      changed += std::max({d[0], d[1], d[2]}) > 25 ? 1 : 0;
    }
  EXPECT_GT(changed, 160 * 120 / 100) << "the opened jaw's state is not what was drawn";
}
}  // namespace
}  // namespace eti::render
