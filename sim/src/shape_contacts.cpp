// Particles against kinematic or static collision shapes: contacts are found once per substep (closest surface point
// within radius + margin, through eti::geometry::closest_surface) and each iteration projects the particle out of the
// contact's tangent half-space, with Coulomb friction against the shape's own motion (Macklin et al. 2014).
#include <algorithm>
#include <cmath>

#include "eti/geometry/query.hpp"
#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
void update_shape_poses(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  const double reach = model.settings.particle_radius_m;
  for (std::size_t s = 0; s < model.shapes.size(); ++s) {
    const Shape& shape = model.shapes[s];
    if (shape.frame < 0) {
      ws.shape_begin_poses[s] = shape.local_pose;
      ws.shape_end_poses[s] = shape.local_pose;
    } else {
      ws.shape_begin_poses[s] = ws.substep_begin_frames[static_cast<std::size_t>(shape.frame)] * shape.local_pose;
      ws.shape_end_poses[s] = ws.substep_end_frames[static_cast<std::size_t>(shape.frame)] * shape.local_pose;
    }
    ws.shape_boxes[s] =
        eti::geometry::world_aabb(shape.geometry, ws.shape_end_poses[s]).inflated(reach + shape.material.margin_m);
  }
}

void detect_shape_contacts(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  const auto& p = ws.predicted;
  const auto& w = model.inverse_masses_per_kg;
  const double radius = model.settings.particle_radius_m;
  const auto capacity = static_cast<std::size_t>(model.settings.max_shape_contacts_per_particle);
  parallel_for(static_cast<std::int64_t>(model.particle_count()), ctx.threads, [&](std::int64_t index) {
    const auto i = static_cast<std::size_t>(index);
    std::size_t count = 0;
    ShapeContactSlot* slots = &ws.contact_slots[i * capacity];
    const std::uint32_t channels = model.phases[i].channels;
    if (w[i] > 0.0 && channels != 0 && ctx.state.particle_active[i]) {
      for (std::size_t s = 0; s < model.shapes.size(); ++s) {
        const Shape& shape = model.shapes[s];
        if ((shape.material.channels & channels) == 0 || !ws.shape_boxes[s].contains(p[i])) continue;
        const double reach = radius + shape.material.margin_m;
        const auto surface = eti::geometry::closest_surface(shape.geometry, ws.shape_end_poses[s], p[i], reach);
        if (!surface || !(surface->signed_distance_m < reach) || !surface->normal.allFinite()) continue;
        ShapeContactSlot contact;
        contact.shape = static_cast<std::int32_t>(s);
        contact.point = surface->point;
        contact.normal = surface->normal;
        contact.depth_m = radius - surface->signed_distance_m;
        contact.shape_displacement =
            surface->point - ws.shape_begin_poses[s].apply(ws.shape_end_poses[s].inverse_apply(surface->point));
        if (count < capacity) {
          slots[count++] = contact;
        } else {  // keep the deepest contacts
          ShapeContactSlot* shallowest = std::min_element(
              slots, slots + capacity, [](const auto& a, const auto& b) { return a.depth_m < b.depth_m; });
          if (shallowest->depth_m < contact.depth_m) *shallowest = contact;
        }
      }
    }
    ws.contact_counts[i] = static_cast<std::uint8_t>(count);
  });
}

void project_shape_contacts(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  auto& p = ws.predicted;
  const auto& x = ctx.state.positions_m;
  const double radius = model.settings.particle_radius_m;
  const auto capacity = static_cast<std::size_t>(model.settings.max_shape_contacts_per_particle);
  parallel_for(static_cast<std::int64_t>(model.particle_count()), ctx.threads, [&](std::int64_t index) {
    const auto i = static_cast<std::size_t>(index);
    for (std::size_t k = 0; k < ws.contact_counts[i]; ++k) {
      ShapeContactSlot& contact = ws.contact_slots[i * capacity + k];
      const double c = contact.normal.dot(p[i] - contact.point) - radius;
      if (c >= 0.0) continue;
      p[i] -= c * contact.normal;
      contact.normal_correction_m -= c;
      const ShapeMaterial& material = model.shapes[static_cast<std::size_t>(contact.shape)].material;
      if (material.static_friction == 0.0 && material.dynamic_friction == 0.0) continue;
      const Eigen::Vector3d relative = (p[i] - x[i]) - contact.shape_displacement;
      const Eigen::Vector3d tangential = relative - relative.dot(contact.normal) * contact.normal;
      const double slip = tangential.norm();
      if (slip < material.static_friction * (-c)) {
        p[i] -= tangential;
      } else if (slip > 0.0) {
        p[i] -= std::min(material.dynamic_friction * (-c) / slip, 1.0) * tangential;
      }
    }
  });
}

void export_shape_contacts(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  const auto capacity = static_cast<std::size_t>(model.settings.max_shape_contacts_per_particle);
  const double inverse_h2 = 1.0 / (ctx.h * ctx.h);
  auto& contacts = ctx.state.contacts;
  contacts.clear();
  for (std::size_t i = 0; i < model.particle_count(); ++i)
    for (std::size_t k = 0; k < ws.contact_counts[i]; ++k) {
      const ShapeContactSlot& slot = ws.contact_slots[i * capacity + k];
      contacts.push_back({static_cast<std::int32_t>(i), slot.shape, slot.point, slot.normal, slot.depth_m,
                          model.masses_kg[i] * slot.normal_correction_m * inverse_h2});
    }
}
}  // namespace eti::sim::detail
