// Particles against collision shapes: resting on every shape type within the margin, the contact list, friction on an
// incline, and shapes carried by kinematic frames.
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

constexpr double radius = 0.01;
constexpr double margin = 0.005;

struct ShapeCase {
  const char* name;
  geo::ShapeGeometry geometry;
  Pose pose;
  double top_y;  // the height of the surface under the drop point
  Eigen::Vector2d drop_xz{0.03, 0.02};
};

std::vector<ShapeCase> shape_cases() {
  std::vector<ShapeCase> cases;
  const Pose identity = Pose::identity();
  Pose turned;
  turned.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  cases.push_back({"plane", geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, identity, 0.0});
  cases.push_back({"sphere", geo::Sphere{0.2}, identity, 0.2, {0.0, 0.0}});  // curved: dropped on the top
  cases.push_back({"box", geo::Box{Eigen::Vector3d(0.2, 0.1, 0.2)}, turned, 0.1});
  cases.push_back({"capsule", geo::Capsule{0.1, 0.2}, turned, 0.1, {0.0, 0.0}});
  std::vector<Eigen::Vector3d> corners;
  for (int k = 0; k < 8; ++k) corners.emplace_back(k & 1 ? 0.2 : -0.2, k & 2 ? 0.1 : -0.1, k & 4 ? 0.2 : -0.2);
  cases.push_back({"convex_hull", geo::ConvexHull::build(corners), turned, 0.1});
  const auto box_mesh = geo::TriangleMesh::build(geo::make_box_mesh(Eigen::Vector3d(0.2, 0.1, 0.2), 2));
  cases.push_back({"triangle_mesh", box_mesh, turned, 0.1});
  geo::SdfBuildOptions sdf_options;
  sdf_options.spacing_m = 0.01;
  cases.push_back({"sdf_grid", geo::build_signed_distance_grid(*box_mesh, sdf_options), turned, 0.1});
  return cases;
}

TEST(SimShapes, ParticleRestsOnEveryShapeTypeWithinTheMargin) {
  for (const ShapeCase& shape : shape_cases()) {
    SCOPED_TRACE(shape.name);
    ModelBuilder builder;
    builder.settings().substeps = 4;
    builder.settings().iterations = 2;
    builder.settings().particle_radius_m = radius;
    const double mass = 0.003;
    const auto particle = builder.add_particle({shape.drop_xz.x(), 0.35, shape.drop_xz.y()}, mass);
    ShapeMaterial material;
    material.margin_m = margin;
    material.static_friction = 0.5;
    material.dynamic_friction = 0.4;
    builder.add_shape(shape.geometry, shape.pose, material);
    const Model model = builder.build();
    State state = initial_state(model);
    ASSERT_EQ(run(model, state, 90), SolverStatus::ok) << state.failure;  // 1.5 s: falls 0.25 m and settles
    const Eigen::Vector3d x = state.positions_m[static_cast<std::size_t>(particle)];
    const auto surface = geo::closest_surface(shape.geometry, shape.pose, x, 1.0);
    ASSERT_TRUE(surface.has_value());
    EXPECT_GE(surface->signed_distance_m, radius - 1e-9);
    EXPECT_LE(surface->signed_distance_m, radius + margin);
    EXPECT_LT(state.velocities_m_per_s[0].norm(), 1e-6);
    EXPECT_NEAR(x.x(), shape.drop_xz.x(), 1e-9);  // it did not slide (the surface is level there)
    EXPECT_NEAR(x.z(), shape.drop_xz.y(), 1e-9);
    EXPECT_NEAR(x.y(), shape.top_y + radius, 1e-3);  // 1 mm: the SDF grid's trilinear surface is within that
    // The contact list reports it, with the force that holds the particle up: m g.
    ASSERT_EQ(state.contacts.size(), 1u);
    const Contact& contact = state.contacts[0];
    EXPECT_EQ(contact.particle, particle);
    EXPECT_EQ(contact.shape, 0);
    EXPECT_GT(contact.normal.y(), 0.99);
    EXPECT_NEAR(contact.normal_force_N, mass * 9.81, 1e-6 * mass * 9.81);
    // Depth is measured at the predicted position, which gravity moved g h^2 into the surface.
    const double h = model.substep_dt_s();
    EXPECT_NEAR(contact.depth_m, 9.81 * h * h, 1e-6);
  }
}

TEST(SimShapes, FrictionHoldsOrLetsGoOnAnIncline) {
  const double slope = 20.0 * std::numbers::pi / 180.0;  // tan = 0.364
  for (const double mu : {0.0, 0.6}) {
    ModelBuilder builder;
    builder.settings().substeps = 4;
    builder.settings().particle_radius_m = radius;
    const Eigen::Vector3d normal(-std::sin(slope), std::cos(slope), 0.0);
    const auto particle = builder.add_particle(radius * normal, 0.01);
    ShapeMaterial material;
    material.margin_m = margin;
    material.static_friction = mu;
    material.dynamic_friction = mu;
    builder.add_shape(geo::Plane{normal, 0.0}, Pose::identity(), material);
    const Model model = builder.build();
    State state = initial_state(model);
    ASSERT_EQ(run(model, state, 60), SolverStatus::ok);
    const double travelled = (state.positions_m[static_cast<std::size_t>(particle)] - radius * normal).norm();
    if (mu == 0.0) {
      const double expected = 0.5 * 9.81 * std::sin(slope) * 1.0;  // g sin(theta) t^2 / 2 at t = 1 s
      EXPECT_NEAR(travelled, expected, 0.02 * expected);
    } else {
      EXPECT_LT(travelled, 1e-9);  // static friction: mu > tan(theta), it stays put
    }
  }
}

TEST(SimShapes, KinematicFrameCarriesShapesAndParticles) {
  ModelBuilder builder;
  builder.settings().substeps = 4;
  builder.settings().iterations = 2;
  builder.settings().particle_radius_m = radius;
  const auto frame = builder.add_frame(Pose::identity());
  ShapeMaterial material;
  material.margin_m = margin;
  builder.add_shape(geo::Box{Eigen::Vector3d(0.1, 0.02, 0.1)}, Pose::identity(), material, frame);  // a tray
  const auto resting = builder.add_particle({0.0, 0.02 + radius, 0.0}, 0.01);
  const auto bound = builder.add_particle({0.05, 0.0, 0.0}, 0.01);
  builder.bind_to_frame(bound, frame);
  const auto held = builder.add_particle({-0.05, 0.1, 0.0}, 0.01);
  const auto hold = builder.add_frame_attachment(held, frame, Stiffness::rigid());
  const Model model = builder.build();
  State state = initial_state(model);
  // Lift the tray 0.2 m over 1 s and turn it 90 degrees about y.
  for (int f = 1; f <= 60; ++f) {
    StepInputs inputs;
    Pose pose;
    pose.position = Eigen::Vector3d(0.0, 0.2 * f / 60.0, 0.0);
    pose.orientation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * std::numbers::pi * f / 60.0, Eigen::Vector3d::UnitY()));
    inputs.frame_poses = {pose};
    ASSERT_EQ(step(model, state, inputs), SolverStatus::ok) << state.failure;
  }
  const Pose& final_pose = state.frame_poses[0];
  EXPECT_NEAR(final_pose.position.y(), 0.2, 1e-15);
  // The kinematic particle is exactly where the frame puts it.
  EXPECT_LT((state.positions_m[static_cast<std::size_t>(bound)] - final_pose.apply({0.05, 0.0, 0.0})).norm(), 1e-15);
  // The rigidly held particle is there too (up to the solve), and the multiplier is its weight.
  EXPECT_LT((state.positions_m[static_cast<std::size_t>(held)] - final_pose.apply({-0.05, 0.1, 0.0})).norm(), 1e-9);
  EXPECT_LT(state.residuals.frame_attachment_m[static_cast<std::size_t>(hold)], 1e-9);
  // The particle lying on the tray rode up with it.
  EXPECT_NEAR(state.positions_m[static_cast<std::size_t>(resting)].y(), 0.2 + 0.02 + radius, 1e-3);
}
}  // namespace
}  // namespace eti::sim
