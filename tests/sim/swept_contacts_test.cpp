// Continuous (swept) shape contacts: a particle moving much farther than its radius in one substep stops on the side
// of a thin shape it came from, for every shape type; a thin kinematic shape swept through a particle pushes it
// ahead; slow particles keep their closest-point contacts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "eti/geometry/convex_hull.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/query.hpp"
#include "eti/geometry/sdf_grid.hpp"
#include "eti/geometry/triangle_mesh.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
namespace geo = eti::geometry;
using testing::run;

constexpr double radius = 0.002;      // m
constexpr double speed = 20.0;        // m/s: 333 mm in a 1/60-s substep, 100x the thickest obstacle below
constexpr double half_thick = 0.001;  // m: the obstacles are 2 mm thick (the sheet: 0)

struct ThinShape {
  const char* name;
  geo::ShapeGeometry geometry;
  double top_y;  // surface height under the particle's path
};

std::vector<ThinShape> thin_shapes() {
  std::vector<ThinShape> shapes;
  const Eigen::Vector3d slab(0.1, half_thick, 0.1);
  shapes.push_back({"plane", geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, 0.0});
  shapes.push_back({"sphere", geo::Sphere{half_thick}, half_thick});
  shapes.push_back({"box", geo::Box{slab}, half_thick});
  // Along z (local x turned onto z), right under the path.
  shapes.push_back({"capsule", geo::Capsule{half_thick, 0.1}, half_thick});
  std::vector<Eigen::Vector3d> corners;
  for (int k = 0; k < 8; ++k)
    corners.emplace_back(k & 1 ? 0.1 : -0.1, k & 2 ? half_thick : -half_thick, k & 4 ? 0.1 : -0.1);
  shapes.push_back({"convex_hull", geo::ConvexHull::build(corners), half_thick});
  const auto slab_mesh = geo::TriangleMesh::build(geo::make_box_mesh(slab, 2));
  shapes.push_back({"closed triangle mesh", slab_mesh, half_thick});
  geo::MeshData sheet;
  sheet.vertices = {{-0.1, 0, -0.1}, {0.1, 0, -0.1}, {0.1, 0, 0.1}, {-0.1, 0, 0.1}};
  sheet.triangles = {{0, 2, 1}, {0, 3, 2}};
  shapes.push_back({"open sheet", geo::TriangleMesh::build(sheet), 0.0});
  geo::SdfBuildOptions sdf_options;
  sdf_options.spacing_m = 0.0005;
  const auto thick_slab = geo::TriangleMesh::build(geo::make_box_mesh(Eigen::Vector3d(0.02, 0.002, 0.02), 2));
  shapes.push_back({"sdf_grid", geo::build_signed_distance_grid(*thick_slab, sdf_options), 0.002});
  return shapes;
}

TEST(SimSweptContacts, AFastParticleStopsOnTheSideOfAThinShapeItCameFrom) {
  for (const ThinShape& shape : thin_shapes()) {
    SCOPED_TRACE(shape.name);
    for (const bool from_below : {false, true}) {
      if (from_below && std::holds_alternative<geo::Plane>(shape.geometry)) continue;  // below a plane is inside
      SCOPED_TRACE(from_below ? "from below" : "from above");
      const double side = from_below ? -1.0 : 1.0;
      const double surface_y = from_below ? shape.top_y - 2.0 * shape.top_y : shape.top_y;  // symmetric shapes
      ModelBuilder builder;
      builder.settings().substeps = 1;
      builder.settings().iterations = 1;
      builder.settings().particle_radius_m = radius;
      builder.settings().gravity_m_per_s2.setZero();
      builder.add_particle({0.0, side * 0.05, 0.0}, 0.001, {}, {0.0, -side * speed, 0.0});
      Pose along_z = Pose::identity();
      if (std::holds_alternative<geo::Capsule>(shape.geometry))
        along_z.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()));
      builder.add_shape(shape.geometry, along_z, ShapeMaterial{});
      const Model model = builder.build();
      State state = initial_state(model);
      ASSERT_EQ(run(model, state, 1), SolverStatus::ok) << state.failure;
      // It met the surface in the first substep and rests on it, a radius off, on its own side.
      EXPECT_NEAR(state.positions_m[0].y(), surface_y + side * radius, 1e-9);
      ASSERT_EQ(state.contacts.size(), 1u);
      EXPECT_NEAR(state.contacts[0].normal.y(), side, 1e-9);
      EXPECT_NEAR(state.contacts[0].point_m.y(), surface_y, 1e-9);
      EXPECT_GT(state.contacts[0].depth_m, 0.05);  // how far past the surface it would have gone
      ASSERT_EQ(run(model, state, 30), SolverStatus::ok) << state.failure;
      EXPECT_NEAR(state.positions_m[0].y(), surface_y + side * radius, 1e-9);
      EXPECT_LT(state.velocities_m_per_s[0].norm(), 1e-9);  // inelastic: no bounce
    }
  }
}

/// One frame with the model's only kinematic frame moved to `position` (no rotation).
void step_with_frame_at(const Model& model, State& state, const Eigen::Vector3d& position) {
  StepInputs inputs;
  Pose pose = Pose::identity();
  pose.position = position;
  inputs.frame_poses = {pose};
  ASSERT_EQ(step(model, state, inputs), SolverStatus::ok) << state.failure;
}

TEST(SimSweptContacts, AThinKinematicShapeSweptThroughAParticlePushesItAhead) {
  ModelBuilder builder;
  builder.settings().substeps = 2;
  builder.settings().iterations = 1;
  builder.settings().particle_radius_m = radius;
  builder.settings().gravity_m_per_s2.setZero();
  const auto frame = builder.add_frame(Pose::identity());
  // A capsule of radius 1 mm along z, moving along +x at 6 m/s (50 mm per substep).
  Pose along_z = Pose::identity();
  along_z.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()));
  builder.add_shape(geo::Capsule{half_thick, 0.1}, along_z, ShapeMaterial{}, frame);
  builder.add_particle({0.05, 0.0, 0.0}, 0.001);
  const Model model = builder.build();
  State state = initial_state(model);
  for (int f = 1; f <= 6; ++f) {
    ASSERT_NO_FATAL_FAILURE(step_with_frame_at(model, state, {0.1 * f, 0.0, 0.0}));
    // Once met (frame 1), the particle stays in front of the capsule, touching it.
    EXPECT_NEAR(state.positions_m[0].x(), 0.1 * f + half_thick + radius, 1e-9) << "frame " << f;
    EXPECT_NEAR(state.positions_m[0].y(), 0.0, 1e-12);
  }
}

TEST(SimSweptContacts, APlaneOnAKinematicFrameSweptThroughAParticleLiftsIt) {
  // A floor (unbounded: its box has infinite corners) rising 60 mm per frame through a particle resting above it.
  ModelBuilder builder;
  builder.settings().substeps = 1;
  builder.settings().particle_radius_m = radius;
  builder.settings().gravity_m_per_s2.setZero();
  const auto frame = builder.add_frame(Pose::identity());
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), ShapeMaterial{}, frame);
  builder.add_particle({0.0, 0.03, 0.0}, 0.001);
  const Model model = builder.build();
  State state = initial_state(model);
  for (int f = 1; f <= 3; ++f) {
    ASSERT_NO_FATAL_FAILURE(step_with_frame_at(model, state, {0.0, 0.06 * f, 0.0}));
    EXPECT_NEAR(state.positions_m[0].y(), 0.06 * f + radius, 1e-9) << "frame " << f;
  }
}

TEST(SimSweptContacts, ASlowParticleKeepsItsClosestPointContact) {
  // 1 mm per substep against a 2 mm radius: no sweep; the particle lands a radius above a plane as before, with the
  // depth measured at the predicted position.
  ModelBuilder builder;
  builder.settings().substeps = 1;
  builder.settings().particle_radius_m = radius;
  builder.settings().gravity_m_per_s2.setZero();
  builder.add_particle({0.0, 0.0025, 0.0}, 0.001, {}, {0.0, -0.06, 0.0});
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), ShapeMaterial{});
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(run(model, state, 1), SolverStatus::ok) << state.failure;
  EXPECT_NEAR(state.positions_m[0].y(), radius, 1e-12);
  ASSERT_EQ(state.contacts.size(), 1u);
  EXPECT_NEAR(state.contacts[0].depth_m, radius - (0.0025 - 0.001), 1e-12);
  EXPECT_NEAR(state.contacts[0].point_m.y(), 0.0, 1e-12);
}
}  // namespace
}  // namespace eti::sim
