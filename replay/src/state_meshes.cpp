#include "eti/replay/state_meshes.hpp"

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"

namespace eti::render {

std::vector<Eigen::Vector3d> ett_centreline(const airway::AirwayScene& scene, const sim::State& state) {
  const airway::ParticleRange& ett = scene.bodies.ett;
  std::vector<Eigen::Vector3d> centres;
  if (ett.count < 6 || ett.end() > static_cast<std::int32_t>(state.positions_m.size())) return centres;
  for (std::int32_t ring = 0; ring < ett.count / 3; ++ring) {
    const auto first = static_cast<std::size_t>(ett.first + 3 * ring);
    centres.push_back((state.positions_m[first] + state.positions_m[first + 1] + state.positions_m[first + 2]) / 3.0);
  }
  return centres;
}

geometry::MeshData ett_tube_mesh(const airway::AirwayScene& scene, const sim::State& state, int segments) {
  if (!scene.ett || scene.bodies.ett.count == 0) throw Error("ETT tube: the scene has no ETT");
  const std::vector<Eigen::Vector3d> centres = ett_centreline(scene, state);
  return geometry::make_tube_mesh(centres, 0.5 * scene.ett->outer_diameter_m, segments);
}

geometry::MeshData saliva_spheres_mesh(const airway::AirwayScene& scene, const sim::State& state, double radius_m,
                                       std::size_t& active_count) {
  const airway::ParticleRange& saliva = scene.bodies.saliva;
  active_count = 0;
  geometry::MeshData mesh;
  if (saliva.count == 0) return mesh;
  if (saliva.end() > static_cast<std::int32_t>(state.positions_m.size()) ||
      saliva.end() > static_cast<std::int32_t>(state.particle_active.size()))
    throw Error("saliva spheres: the state is not the scene's (too few particles)");
  const geometry::MeshData unit = geometry::make_icosphere(radius_m, 0);
  Eigen::Vector3d parked = Eigen::Vector3d::Zero();
  for (std::int32_t p = saliva.first; p < saliva.end(); ++p)
    if (state.active(p)) {
      parked = state.positions_m[static_cast<std::size_t>(p)];
      break;
    }
  mesh.vertices.reserve(unit.vertices.size() * static_cast<std::size_t>(saliva.count));
  mesh.triangles.reserve(unit.triangles.size() * static_cast<std::size_t>(saliva.count));
  for (std::int32_t p = saliva.first; p < saliva.end(); ++p) {
    const bool active = state.active(p);
    active_count += active ? 1 : 0;
    const Eigen::Vector3d centre = active ? state.positions_m[static_cast<std::size_t>(p)] : parked;
    const auto shift = static_cast<int>(mesh.vertices.size());
    for (const Eigen::Vector3d& v : unit.vertices) mesh.vertices.push_back(centre + v);
    for (const Eigen::Vector3i& t : unit.triangles) mesh.triangles.push_back(t + Eigen::Vector3i::Constant(shift));
  }
  return mesh;
}
}  // namespace eti::render
