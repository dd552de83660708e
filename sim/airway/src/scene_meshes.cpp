// Render meshes of the scene: bones follow their frames rigidly; soft parts are skinned to their clusters.
#include <algorithm>

#include "anatomy_layout.hpp"
#include "scene_parts.hpp"

namespace eti::airway::detail {
namespace {
bool is_bone(Part part) {
  return part == Part::skull || part == Part::upper_gums || part == Part::mandible || part == Part::neck;
}

// Skins `mesh` to the clusters listed (global Model cluster indices).
geometry::SkinningWeights skin_to(const sim::Model& model, const geometry::MeshData& mesh,
                                  const std::vector<std::int32_t>& clusters, double radius_m) {
  std::vector<Eigen::Vector3d> centres;
  centres.reserve(clusters.size());
  for (const std::int32_t c : clusters) centres.push_back(model.clusters.rest_centers_m[static_cast<std::size_t>(c)]);
  geometry::SkinningOptions options;
  options.radius_m = radius_m;
  options.max_influences = 4;
  geometry::SkinningWeights weights = geometry::compute_skinning_weights(mesh.vertices, centres, options);
  for (std::int32_t& c : weights.clusters) c = clusters[static_cast<std::size_t>(c)];
  return weights;
}
}  // namespace

void add_render_meshes(AirwayScene& scene) {
  const sim::Model& model = scene.model;
  const BodyRanges& bodies = scene.bodies;
  const double h = scene.anatomy.parameters.particle_spacing_m;
  std::vector<std::int32_t> tissue_clusters, tongue_clusters, epiglottis_clusters;
  for (std::int32_t c = 0; c < bodies.tissue_clusters.count; ++c)
    tissue_clusters.push_back(bodies.tissue_clusters.first + c);
  for (std::int32_t c = 0; c < bodies.tongue_clusters.count; ++c)
    tongue_clusters.push_back(bodies.tongue_clusters.first + c);
  // The epiglottis mesh follows only clusters holding epiglottis particles (seed 5.4.2: the wrong clusters removed
  // from its skinned vertices too), which include its extra cluster.
  for (const std::int32_t c : tissue_clusters) {
    const auto begin = model.clusters.offsets[static_cast<std::size_t>(c)];
    const auto end = model.clusters.offsets[static_cast<std::size_t>(c) + 1];
    const auto count = static_cast<std::size_t>(
        std::count_if(model.clusters.members.begin() + begin, model.clusters.members.begin() + end,
                      [&](std::int32_t p) { return bodies.epiglottis.contains(p); }));
    if (2 * count > static_cast<std::size_t>(end - begin)) epiglottis_clusters.push_back(c);
  }
  epiglottis_clusters.push_back(bodies.epiglottis_cluster.first);
  const auto frame_of = [&](Carrier carrier) {
    return carrier == Carrier::head ? scene.frames.head
                                    : (carrier == Carrier::mandible ? scene.frames.mandible : scene.frames.table);
  };
  for (const AnatomyPart& part : scene.anatomy.parts) {
    RenderMesh mesh;
    mesh.part = part.part;
    mesh.rest_mesh = part.mesh;
    if (is_bone(part.part)) {
      mesh.rigid_frame = frame_of(part.carrier);
    } else if (part.part == Part::tongue) {
      mesh.skinning = skin_to(model, part.mesh, tongue_clusters, 1.5 * kTongueClusters.member_radius * h);
    } else if (part.part == Part::epiglottis) {
      mesh.skinning = skin_to(model, part.mesh, epiglottis_clusters, 1.5 * kTissueClusters.member_radius * h);
    } else {
      mesh.skinning = skin_to(model, part.mesh, tissue_clusters, 1.5 * kTissueClusters.member_radius * h);
    }
    scene.meshes.push_back(std::move(mesh));
  }
}
}  // namespace eti::airway::detail
