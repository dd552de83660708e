// The spatial hash against brute force: a dense clump and a sparse thin line (a tube's particles), queried from
// points near members, inside, at the edges and far outside the members' box; every member within reach is visited
// once, and a near-cell scan visits exactly the members of the 27 cells around the query's cell.
#include "../../sim/src/spatial_hash.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

namespace eti::sim::detail {
namespace {
struct HashCase {
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::int32_t> members;
};

HashCase clump(std::mt19937_64& generator) {
  std::uniform_real_distribution<double> unit(-0.01, 0.01);
  HashCase c;
  for (int i = 0; i < 600; ++i) {
    c.positions.emplace_back(unit(generator), unit(generator), unit(generator));
    if (i % 3 != 0) c.members.push_back(i);  // a subset, ascending
  }
  return c;
}

HashCase thin_line(std::mt19937_64& generator) {  // 200 members over 0.3 m: far more cells than 8 per member
  std::uniform_real_distribution<double> along(0.0, 0.3), across(-0.001, 0.001);
  HashCase c;
  for (int i = 0; i < 200; ++i) {
    c.positions.emplace_back(along(generator), across(generator), 0.2 * along(generator));
    c.members.push_back(i);
  }
  return c;
}

void expect_matches_brute_force(const HashCase& c, double cell_m, std::mt19937_64& generator) {
  SpatialHash hash;
  hash.build(c.members, c.positions, cell_m, Parallelism{1, 1024, {}});
  Eigen::Vector3d low = c.positions[static_cast<std::size_t>(c.members.front())];
  Eigen::Vector3d high = low;
  for (const auto m : c.members) {
    low = low.cwiseMin(c.positions[static_cast<std::size_t>(m)]);
    high = high.cwiseMax(c.positions[static_cast<std::size_t>(m)]);
  }
  // Queries over the box grown by four cells on every side: inside, at its faces and beyond them.
  const Eigen::Vector3d grow = Eigen::Vector3d::Constant(4.0 * cell_m);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int found_within = 0, found_near = 0;
  for (int q = 0; q < 3000; ++q) {
    const Eigen::Vector3d t(unit(generator), unit(generator), unit(generator));
    // Every other query within two cells of a member (a thin line is rarely near a point of its box).
    const auto& member =
        c.positions[static_cast<std::size_t>(c.members[static_cast<std::size_t>(q) % c.members.size()])];
    const Eigen::Vector3d point = q % 2 == 0
                                      ? Eigen::Vector3d((low - grow) + t.cwiseProduct(high - low + 2.0 * grow))
                                      : Eigen::Vector3d(member + (4.0 * t - Eigen::Vector3d::Constant(2.0)) * cell_m);
    const Eigen::Vector3i cell = hash.cell_of(point);
    std::multiset<std::int32_t> within, near, expected_within, expected_near;
    hash.for_each_within(point, cell_m, [&](std::int32_t j, const Eigen::Vector3d& x) {
      if ((x - point).norm() < cell_m) within.insert(j);
      return true;
    });
    hash.for_each_near_cell(cell, [&](std::int32_t j, const Eigen::Vector3d&) {
      near.insert(j);
      return true;
    });
    for (const auto m : c.members) {
      const Eigen::Vector3d& x = c.positions[static_cast<std::size_t>(m)];
      if ((x - point).norm() < cell_m) expected_within.insert(m);
      if (((hash.cell_of(x) - cell).array().abs() <= 1).all()) expected_near.insert(m);
    }
    ASSERT_EQ(within, expected_within) << "query " << q;
    ASSERT_EQ(near, expected_near) << "query " << q;
    found_within += static_cast<int>(within.size());
    found_near += static_cast<int>(near.size());
  }
  EXPECT_GT(found_within, 100);  // the queries did find members (the comparison is not of empty sets)
  EXPECT_GT(found_near, found_within);
}

TEST(SimSpatialHash, DenseClumpMatchesBruteForce) {
  std::mt19937_64 generator(11);
  expect_matches_brute_force(clump(generator), 0.003, generator);
}

TEST(SimSpatialHash, SparseThinLineMatchesBruteForceInsideAndOutsideItsBox) {
  std::mt19937_64 generator(12);
  expect_matches_brute_force(thin_line(generator), 0.002, generator);
}
}  // namespace
}  // namespace eti::sim::detail
