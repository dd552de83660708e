// Saliva (seed 5.4.3): position-based fluid emitted from the salivary duct openings at random speeds (the engine's
// emitters draw from the seeded RNG in State), highly viscous, removed by the suction catheter.
#include <cmath>

#include "anatomy_layout.hpp"
#include "scene_parts.hpp"

namespace eti::airway::detail {
void add_saliva(AirwayScene& scene, sim::ModelBuilder& builder) {
  const AnatomyLayout& layout = *scene.anatomy.layout;
  const double h = scene.anatomy.parameters.particle_spacing_m;
  sim::FluidSettings fluid;
  fluid.rest_density_kg_per_m3 = 1005.0;  // saliva
  fluid.kernel_radius_m = 2.0 * h;
  fluid.xsph_viscosity = 0.5;  // high viscosity: saliva is a viscous, stringy fluid
  builder.set_fluid(fluid);
  const double particle_mass = fluid.rest_density_kg_per_m3 * h * h * h;
  const std::size_t first = builder.particle_count();
  const int pool_per_gland = scene.saliva.pool_per_gland;
  for (const Eigen::Vector3d& gland : scene.anatomy.landmarks.salivary_glands_m) {
    sim::ModelBuilder::FluidEmitterSpec spec;
    spec.frame = scene.frames.head;
    spec.local_point_m = gland;
    // Into the mouth: toward the oral centreline.
    const Eigen::Vector3d toward_axis =
        layout.lips + layout.oral_direction.dot(gland - layout.lips) * layout.oral_direction - gland;
    spec.local_direction = toward_axis.normalized();
    spec.cone_half_angle_rad = 0.5;
    spec.rate_per_s = scene.saliva.rate_per_s / static_cast<double>(scene.anatomy.landmarks.salivary_glands_m.size());
    spec.min_speed_m_per_s = 0.005;
    spec.max_speed_m_per_s = 0.02;
    spec.pool_size = pool_per_gland;
    spec.particle_mass_kg = particle_mass;
    spec.phase.group = static_cast<std::int32_t>(Body::saliva);
    spec.phase.flags = sim::phase_flags::fluid;
    spec.phase.channels = channel::body_sdf | channel::particles | channel::suction | channel::lumen_shell;
    builder.add_fluid_emitter(spec);
  }
  scene.bodies.saliva = {static_cast<std::int32_t>(first), static_cast<std::int32_t>(builder.particle_count() - first)};
}
}  // namespace eti::airway::detail
