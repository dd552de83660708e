// Particles against kinematic or static collision shapes: contacts are found once per substep (closest surface point
// within radius + margin, through eti::geometry::closest_surface, or where the substep's path enters the shape for a
// particle moving farther than its radius) and each iteration projects the particle out of the contact's tangent
// half-space, with Coulomb friction against the shape's own motion (Macklin et al. 2014).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <variant>

#include "eti/geometry/query.hpp"
#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
void update_shape_poses(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  const double reach = model.settings.particle_radius_m;
  ws.largest_shape_motion_m = 0.0;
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
    // A rigid motion displaces points by an affine map, so over the box its largest displacement is at a corner.
    double motion = 0.0;
    if (shape.frame >= 0 && shape.material.swept) {
      const eti::geometry::Aabb& box = ws.shape_boxes[s];
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d q(corner & 1 ? box.max.x() : box.min.x(), corner & 2 ? box.max.y() : box.min.y(),
                                corner & 4 ? box.max.z() : box.min.z());
        const double moved = (ws.shape_end_poses[s].apply(ws.shape_begin_poses[s].inverse_apply(q)) - q).norm();
        // An unbounded box (a plane's) has infinite corners: no bound, every particle is a candidate.
        motion = std::isfinite(moved) ? std::max(motion, moved) : std::numeric_limits<double>::infinity();
      }
    }
    ws.shape_motion_bounds_m[s] = motion;
    ws.largest_shape_motion_m = std::max(ws.largest_shape_motion_m, motion);
  }
}

namespace {
/// Continuous detection for a particle that moves more than its radius relative to the shape in this substep: the
/// path from where it started (carried along with the shape's own motion) to its predicted position, and a radius
/// on, is cast against the shape at the substep's end pose, and where the path enters the solid (or crosses a sheet)
/// the contact is the tangent plane there, seen from the side it came from. Without it a thin obstacle (a 1 mm capsule,
/// an open sheet) is jumped whenever the particle moves farther than the shape is thick, however large the margin.
std::optional<ShapeContactSlot> swept_contact(const Shape& shape, const Pose& begin_pose, const Pose& end_pose,
                                              const eti::geometry::Aabb& shape_box, const Eigen::Vector3d& start,
                                              const Eigen::Vector3d& predicted, double radius) {
  const Eigen::Vector3d from = shape.frame >= 0 ? end_pose.apply(begin_pose.inverse_apply(start)) : start;
  const Eigen::Vector3d path = predicted - from;
  const double length = path.norm();
  if (!(length > radius)) return std::nullopt;
  eti::geometry::Aabb path_box = eti::geometry::Aabb::empty();
  path_box.expand(from);
  path_box.expand(predicted);
  if (!path_box.overlaps(shape_box)) return std::nullopt;
  // Cast a radius beyond the predicted position: a surface the particle's sphere ends on is met by the path's own
  // line, with the face's normal (the closest point of a point lying on an open sheet has no defined side).
  const auto hit = eti::geometry::ray_cast(shape.geometry, end_pose, from, path, length + radius);
  if (!hit || !hit->normal.allFinite()) return std::nullopt;
  Eigen::Vector3d normal = hit->normal;
  const auto* mesh = std::get_if<eti::geometry::TriangleMeshShape>(&shape.geometry);
  if (mesh && !(*mesh)->is_closed() && normal.dot(path) > 0.0) normal = -normal;  // a sheet: the side it came from
  if (!(normal.dot(path) < 0.0)) return std::nullopt;  // leaving a solid it started in: the closest point handles it
  ShapeContactSlot contact;
  contact.point = hit->point;
  contact.normal = normal;
  contact.depth_m = radius - normal.dot(predicted - hit->point);
  return contact;
}
}  // namespace

void detect_shape_contacts(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  const auto& p = ws.predicted;
  const auto& x = ctx.state.positions_m;
  const auto& w = model.inverse_masses_per_kg;
  const double radius = model.settings.particle_radius_m;
  const auto capacity = static_cast<std::size_t>(model.settings.max_shape_contacts_per_particle);
  // Dealt in runs: the costly lookups (the tongue's, the tube's) are a few blocks of the particle range, which
  // static halves split unequally (detection 2.0 -> 1.5 ms/frame on term-default at 2 threads).
  parallel_for_interleaved(
      static_cast<std::int64_t>(model.particle_count()), ctx.threads, 256, [&](std::int64_t index) {
        const auto i = static_cast<std::size_t>(index);
        std::size_t count = 0;
        ShapeContactSlot* slots = &ws.contact_slots[i * capacity];
        const std::uint16_t list = ws.particle_shape_lists[i];
        if (w[i] > 0.0 && list != Workspace::no_shapes && ctx.state.particle_active[i]) {
          // Cheap rejection first (most particles, most substeps): a relative path is at most the particle's own motion
          // plus the most any point of the shape's box moved.
          const double own_motion = (p[i] - x[i]).norm();
          const bool may_sweep = own_motion + ws.largest_shape_motion_m > radius;
          for (const std::int32_t touched : ws.shape_lists[list]) {
            const auto s = static_cast<std::size_t>(touched);
            const Shape& shape = model.shapes[s];
            // The path's entry wins over the closest point at the predicted position, which may lie past a thin shape.
            std::optional<ShapeContactSlot> found =
                may_sweep && shape.material.swept && own_motion + ws.shape_motion_bounds_m[s] > radius
                    ? swept_contact(shape, ws.shape_begin_poses[s], ws.shape_end_poses[s], ws.shape_boxes[s], x[i],
                                    p[i], radius)
                    : std::nullopt;
            if (!found && ws.shape_boxes[s].contains(p[i])) {
              const double reach = radius + shape.material.margin_m;
              const auto surface = eti::geometry::closest_surface(shape.geometry, ws.shape_end_poses[s], p[i], reach);
              if (surface && surface->signed_distance_m < reach && surface->normal.allFinite()) {
                found.emplace();
                found->point = surface->point;
                found->normal = surface->normal;
                found->depth_m = radius - surface->signed_distance_m;
              }
            }
            if (!found) continue;
            ShapeContactSlot& contact = *found;
            contact.shape = static_cast<std::int32_t>(s);
            contact.shape_displacement =
                contact.point - ws.shape_begin_poses[s].apply(ws.shape_end_poses[s].inverse_apply(contact.point));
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
  // The projections visit only these (a few hundred of the ETI scene's 15,000 particles).
  ws.contacted_particles.clear();
  for (std::size_t i = 0; i < ws.contact_counts.size(); ++i)
    if (ws.contact_counts[i] != 0) ws.contacted_particles.push_back(static_cast<std::int32_t>(i));
}

void project_shape_contacts(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  auto& p = ws.predicted;
  const auto& x = ctx.state.positions_m;
  const double radius = model.settings.particle_radius_m;
  const auto capacity = static_cast<std::size_t>(model.settings.max_shape_contacts_per_particle);
  parallel_for(static_cast<std::int64_t>(ws.contacted_particles.size()), ctx.threads, [&](std::int64_t index) {
    const auto i = static_cast<std::size_t>(ws.contacted_particles[static_cast<std::size_t>(index)]);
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
