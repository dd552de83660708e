#include "eti/interaction/calibration.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "eti/common/error.hpp"
#include "eti/interaction/sensor.hpp"

namespace ei = eti::interaction;

namespace {
Eigen::Matrix3d known_rotation() {
  return Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
}
const Eigen::Vector3d known_translation(0.12, -0.34, 0.56);

std::vector<ei::PointPair> exact_pairs(int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> coordinate(-0.2, 0.2);
  std::vector<ei::PointPair> pairs;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), coordinate(rng));
    pairs.push_back({p, known_rotation() * p + known_translation});
  }
  return pairs;
}
}  // namespace

TEST(Calibration, RecoversAKnownTransformExactly) {
  const ei::RigidFit fit = ei::fit_rigid_transform(exact_pairs(8, 7));
  EXPECT_LT((fit.rotation - known_rotation()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((fit.translation_m - known_translation).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(fit.rms_residual_m, 1e-9);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  EXPECT_EQ(fit.pair_count, 8u);
  // The pose form is the same transform.
  const Eigen::Vector3d probe(0.05, 0.02, -0.07);
  EXPECT_LT((fit.pose().apply(probe) - (known_rotation() * probe + known_translation)).norm(), 1e-9);
}

TEST(Calibration, ThreePointsSuffice) {
  const ei::RigidFit fit = ei::fit_rigid_transform(exact_pairs(3, 11));
  EXPECT_LT((fit.rotation - known_rotation()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((fit.translation_m - known_translation).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Calibration, CoplanarPointsNeedTheReflectionFix) {
  // Four points in a plane: the cross-covariance has a zero singular value and plain V U^T can come out as a
  // reflection; the fix must return the proper rotation.
  std::vector<ei::PointPair> pairs;
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, 0.1, 0), Eigen::Vector3d(0.1, 0.1, 0)})
    pairs.push_back({p, known_rotation() * p + known_translation});
  const ei::RigidFit fit = ei::fit_rigid_transform(pairs);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((fit.rotation - known_rotation()).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Calibration, ReportsTheRmsOfKnownResiduals) {
  // Offsets +d and -d along the plane normal on a symmetric square keep the optimum at the true transform (the
  // perturbations have zero mean and zero moment), so the RMS is exactly d.
  const double d = 0.002;
  std::vector<ei::PointPair> pairs;
  const Eigen::Vector3d corners[4] = {{0.1, 0.1, 0}, {-0.1, 0.1, 0}, {-0.1, -0.1, 0}, {0.1, -0.1, 0}};
  const double signs[4] = {1, -1, 1, -1};
  for (int i = 0; i < 4; ++i)
    pairs.push_back(
        {corners[i], known_rotation() * (corners[i] + Eigen::Vector3d(0, 0, signs[i] * d)) + known_translation});
  const ei::RigidFit fit = ei::fit_rigid_transform(pairs);
  EXPECT_NEAR(fit.rms_residual_m, d, 1e-12);
  EXPECT_NEAR(fit.max_residual_m, d, 1e-12);
}

TEST(Calibration, RejectsTooFewAndCollinearPoints) {
  EXPECT_THROW(ei::fit_rigid_transform(exact_pairs(2, 3)), eti::Error);
  std::vector<ei::PointPair> collinear;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d p = Eigen::Vector3d(1, 2, 3) * (0.01 * i);
    collinear.push_back({p, p});
  }
  try {
    ei::fit_rigid_transform(collinear);
    FAIL() << "collinear points accepted";
  } catch (const eti::Error& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
}

TEST(Calibration, CsvHeaderCommentsAndErrorsNamingTheLine) {
  const auto pairs =
      ei::parse_point_pairs_csv("dx,dy,dz,wx,wy,wz\n# comment\n1,2,3,4,5,6\n\n0.5, 0.25 ,0,1e-3,2,3\n", "p.csv");
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[1].device_m, Eigen::Vector3d(0.5, 0.25, 0));
  EXPECT_EQ(pairs[1].world_m, Eigen::Vector3d(1e-3, 2, 3));
  try {
    ei::parse_point_pairs_csv("1,2,3,4,5,6\n1,2,x,4,5,6\n", "p.csv");
    FAIL();
  } catch (const eti::Error& e) {
    EXPECT_NE(std::string(e.what()).find("p.csv:2:"), std::string::npos) << e.what();
  }
  try {
    ei::parse_point_pairs_csv("# pairs\n  \n1,2,3,4,5,6\n\n1,2,3,4,5,x\n", "p.csv");
    FAIL();
  } catch (const eti::Error& e) {
    EXPECT_NE(std::string(e.what()).find("p.csv:5: expected 6 numbers"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ei::parse_point_pairs_csv("1,2,3,4,5\n", "p.csv"), eti::Error);
  EXPECT_THROW(ei::parse_point_pairs_csv("1,2,3,4,5,6,7\n", "p.csv"), eti::Error);
  EXPECT_THROW(ei::parse_point_pairs_csv("1,2,3,4,5,nan\n", "p.csv"), eti::Error);
}

TEST(Sensor, WorldPoseAppliesTheCalibrationAndTimeMovesForward) {
  eti::geometry::Pose calibration;
  calibration.position = Eigen::Vector3d(1, 0, 0);
  calibration.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  ei::Sensor sensor("laryngoscope", calibration);
  ei::SensorSample sample;
  sample.time_s = 1.0;
  sample.pose.position = Eigen::Vector3d(0.1, 0, 0);
  sample.activations = {1.0, 0.25};
  sensor.update(sample);
  EXPECT_LT((sensor.world_pose().position - Eigen::Vector3d(1, 0.1, 0)).norm(), 1e-15);
  EXPECT_EQ(sensor.activation(1), 0.25);
  EXPECT_EQ(sensor.activation(5, -1.0), -1.0);
  sample.time_s = 0.5;
  EXPECT_THROW(sensor.update(sample), eti::Error);
}
