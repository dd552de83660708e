#pragma once
// The pieces build_airway_scene is assembled from (scene_bodies.cpp, scene_saliva.cpp, scene_meshes.cpp).
#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "eti/airway/scene.hpp"
#include "eti/sim/builder.hpp"

namespace eti::airway::detail {
/// Greedy clusters over tissue + epiglottis (wrong epiglottis assignments removed, its extra cluster added) and over
/// the tongue (its own spacing and stiffness). Fills the cluster ranges of scene.bodies.
void add_soft_body_clusters(AirwayScene& scene, sim::ModelBuilder& builder);
/// Springs from the tongue's underside to the closest mouth-floor particles within a threshold, and from the
/// epiglottis base to the tissue it grows from.
void add_tongue_and_epiglottis_springs(AirwayScene& scene, sim::ModelBuilder& builder);
/// The ETT particle tube; its first rings are bound to the connector frame.
void add_ett(AirwayScene& scene, sim::ModelBuilder& builder);
/// Saliva emitters at the salivary glands (position-based fluid, seeded RNG in State).
void add_saliva(AirwayScene& scene, sim::ModelBuilder& builder);
/// Render meshes: bones rigid on their frames, soft parts skinned to their clusters.
void add_render_meshes(AirwayScene& scene);

/// Points bucketed in cubic cells for "is any point within r" queries.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double cell_m);
  bool any_within(const Eigen::Vector3d& p, double radius_m) const;

 private:
  std::int64_t key(const Eigen::Vector3i& cell) const;
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const;
  double cell_m_;
  std::unordered_map<std::int64_t, std::vector<Eigen::Vector3d>> cells_;
};

/// Cluster tuning (seed 5.4.2: different spacing and stiffness per tissue), in particle spacings.
struct ClusterTuning {
  double seed_spacing = 0.0;
  double member_radius = 0.0;
  double stiffness = 0.0;
};
inline constexpr ClusterTuning kTissueClusters{2.5, 3.5, 0.6};
inline constexpr ClusterTuning kTongueClusters{2.0, 3.0, 1.0};
inline constexpr double kEpiglottisClusterStiffness = 0.5;
/// ETT bending cluster: compliance of each member's spring to the tube's rigid fit is this over the tube's E I (tip
/// sag goes as weight / E I), chosen so the 3.0 mm tube (E I 2.56e-4 N m^2) compliance 10 m/N held horizontally by
/// its connector sags 6 mm at the tip (real tube: w L^4 / 8 E I = 8.7 mm; tested).
inline constexpr double kEttBendingComplianceTimesEI_m2 = 2.56e-3;
/// Mass factor of the (kinematic) connector particles in the bending cluster's mass-weighted fit (see add_ett).
inline constexpr double kEttConnectorFitMassFactor = 1e4;
}  // namespace eti::airway::detail
