#include "eti/interaction/rigid_layer.hpp"

#include <btBulletDynamicsCommon.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "capsule_mesh_algorithm.hpp"
#include "eti/common/error.hpp"
#include "eti/interaction/segment_triangle.hpp"

namespace eti::interaction {
namespace {
constexpr int proxy_user_index = -2;

btVector3 to_bt(const Eigen::Vector3d& v) {
  return {static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()), static_cast<btScalar>(v.z())};
}
Eigen::Vector3d to_eigen(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btTransform to_bt(const Pose& pose) {
  const Eigen::Quaterniond& q = pose.orientation;
  return btTransform(btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()),
                                  static_cast<btScalar>(q.z()), static_cast<btScalar>(q.w())),
                     to_bt(pose.position));
}
Pose to_pose(const btTransform& transform) {
  const btQuaternion q = transform.getRotation();
  Pose pose;
  pose.position = to_eigen(transform.getOrigin());
  pose.orientation = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized();
  return pose;
}
bool finite_pose(const Pose& pose) {
  return pose.position.allFinite() && pose.orientation.coeffs().allFinite() &&
         std::abs(pose.orientation.norm() - 1.0) < 1e-6;
}
// Where a ray from outside first enters a capsule (segment a-b, radius r): the nearest entry into its cylinder
// (within the segment's span) or either end sphere; nothing when it misses or starts inside.
std::optional<double> ray_capsule_entry(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                        const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
  if (closest_segment_segment(origin, origin, a, b).distance_m < r) return std::nullopt;  // inside
  const Eigen::Vector3d ab = b - a, ao = origin - a;
  const double length_sq = ab.squaredNorm();
  std::optional<double> best;
  auto keep = [&](double t) {
    if (t >= 0.0 && (!best || t < *best)) best = t;
  };
  // Cylinder: |(o + t d - a) x ab|^2 = r^2 |ab|^2.
  const double d_ab = direction.dot(ab), ao_ab = ao.dot(ab);
  const double qa = length_sq - d_ab * d_ab;
  const double qb = length_sq * direction.dot(ao) - ao_ab * d_ab;
  const double qc = length_sq * ao.squaredNorm() - ao_ab * ao_ab - r * r * length_sq;
  if (qa > 1e-12 * length_sq) {
    const double h = qb * qb - qa * qc;
    if (h >= 0.0) {
      const double t = (-qb - std::sqrt(h)) / qa;
      const double y = ao_ab + t * d_ab;
      if (y >= 0.0 && y <= length_sq) keep(t);
    }
  }
  for (const Eigen::Vector3d* centre : {&a, &b}) {  // |o + t d - c|^2 = r^2
    const Eigen::Vector3d oc = origin - *centre;
    const double half_b = direction.dot(oc), h = half_b * half_b - (oc.squaredNorm() - r * r);
    if (h >= 0.0) keep(-half_b - std::sqrt(h));
  }
  return best;
}
// Rotation vector (axis * angle, shortest way) that turns `from` into `to`, in world coordinates.
Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& from, const Eigen::Quaterniond& to) {
  Eigen::Quaterniond delta = to * from.conjugate();
  if (delta.w() < 0.0) delta.coeffs() = -delta.coeffs();
  const Eigen::AngleAxisd angle_axis(delta.normalized());
  return angle_axis.axis() * angle_axis.angle();
}
}  // namespace

// A BVH triangle mesh whose refit takes the bounds the caller already has: Bullet's own refitTree recomputes the
// local AABB with six passes over every triangle (recalcLocalAabb), which cost as much as the refit itself.
class RefittableMeshShape final : public btBvhTriangleMeshShape {
 public:
  using btBvhTriangleMeshShape::btBvhTriangleMeshShape;
  void refit_within(const btVector3& lower, const btVector3& upper) {
    getOptimizedBvh()->refit(m_meshInterface, lower, upper);
    m_localAabbMin = lower;
    m_localAabbMax = upper;
  }
};

struct StaticMesh {
  std::string name;
  MeshRole role = MeshRole::blocking;
  std::vector<btScalar> vertices;  // x y z per vertex (Bullet reads them in place)
  std::vector<int> indices;
  std::vector<std::int32_t> labels;  // per triangle (per capsule of a chain)
  // A capsule chain's polyline and radius in double (its own frame), for closed-form ray casts.
  std::vector<Eigen::Vector3d> chain_polyline_m;
  double chain_radius_m = 0.0;
  // Declared in dependency order so they are destroyed object -> shape (or chain, then its capsules) -> interface
  // -> arrays.
  std::unique_ptr<btTriangleIndexVertexArray> mesh_interface;
  std::unique_ptr<RefittableMeshShape> shape;  // a triangle mesh, or
  std::vector<std::unique_ptr<btCapsuleShapeX>> chain_capsules;
  std::unique_ptr<btCompoundShape> chain;  // a capsule chain (shape stays null)
  std::unique_ptr<btCollisionObject> object;
};

namespace {
// Sensing meshes take no part in the proxy's dynamics: mask 0 keeps them out of every broadphase pair, so Bullet's
// substeps never run their narrowphase (the big soft-tissue meshes around the blade cost most of the rigid layer);
// gather_contacts queries them once per step instead. Ray casts filter by user index and still see them.
int collision_mask(MeshRole role) {
  return role == MeshRole::sensing ? 0 : btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter;
}
}  // namespace

struct RigidLayer::Impl {
  RigidLayerSettings settings;
  std::vector<InstrumentCapsule> capsules;
  CapsuleMeshAlgorithms capsule_mesh;  // registered with the dispatcher, so destroyed after it
  // Bullet objects, declared so that C++ destroys them in the reverse order Bullet needs: bodies and meshes (removed
  // from the world in ~Impl first), then shapes, then the world, then its solver, broadphase, dispatcher, config.
  std::unique_ptr<btDefaultCollisionConfiguration> configuration;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  std::vector<std::unique_ptr<btCapsuleShapeX>> capsule_shapes;
  std::unique_ptr<btCompoundShape> compound;
  std::unique_ptr<btDefaultMotionState> motion_state;
  std::unique_ptr<btRigidBody> proxy;
  std::vector<std::unique_ptr<StaticMesh>> meshes;

  RigidLayerTrack track;
  std::vector<RigidContact> contacts;
  std::function<void(const RigidContact&)> callback;
  std::uint64_t step_count = 0;

  ~Impl() {
    if (!world) return;  // construction failed before the world existed
    for (auto& mesh : meshes) world->removeCollisionObject(mesh->object.get());
    if (proxy) world->removeRigidBody(proxy.get());
  }

  void gather_contacts();
  void rebuild_collision_world();
  /// Puts a static mesh or capsule chain of `shape` into the world under the next id.
  std::int32_t add_static_object(std::unique_ptr<StaticMesh> body, btCollisionShape* shape) {
    body->object = std::make_unique<btCollisionObject>();
    body->object->setCollisionShape(shape);
    const auto id = static_cast<std::int32_t>(meshes.size());
    body->object->setUserIndex(id);
    int flags = btCollisionObject::CF_STATIC_OBJECT;
    if (body->role == MeshRole::sensing) flags |= btCollisionObject::CF_NO_CONTACT_RESPONSE;
    body->object->setCollisionFlags(flags);
    world->addCollisionObject(body->object.get(), btBroadphaseProxy::StaticFilter, collision_mask(body->role));
    meshes.push_back(std::move(body));
    return id;
  }
  void apply_coupling(const Pose& target, const Eigen::Vector3d& target_velocity,
                      const Eigen::Vector3d& target_angular_velocity);
};

namespace {
// Ray casts against the triangle meshes (capsule chains are cast in closed form: Bullet's convex ray test stopped
// 1.3 mm short of a 2.2 mm capsule).
struct TriangleRayCallback : btCollisionWorld::ClosestRayResultCallback {
  TriangleRayCallback(const btVector3& from, const btVector3& to, int filter,
                      const std::vector<std::unique_ptr<StaticMesh>>& all_meshes)
      : ClosestRayResultCallback(from, to), mesh_filter(filter), meshes(all_meshes) {}
  int mesh_filter;
  const std::vector<std::unique_ptr<StaticMesh>>& meshes;
  int triangle = -1;
  bool needsCollision(btBroadphaseProxy* proxy) const override {
    const auto* object = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    const int id = object->getUserIndex();
    return id >= 0 && (mesh_filter < 0 || id == mesh_filter) && meshes[static_cast<std::size_t>(id)]->shape;
  }
  btScalar addSingleResult(btCollisionWorld::LocalRayResult& result, bool normal_in_world) override {
    triangle = result.m_localShapeInfo ? result.m_localShapeInfo->m_triangleIndex : -1;
    return ClosestRayResultCallback::addSingleResult(result, normal_in_world);
  }
};
}  // namespace

namespace {
// One Bullet contact point of the proxy against a static mesh, as the layer reports it (normal from the mesh towards
// the proxy, unit length; the triangle's structure label when the mesh has labels).
RigidContact to_rigid_contact(const btManifoldPoint& point, bool proxy_first, int mesh_id,
                              const std::vector<std::int32_t>& labels) {
  RigidContact contact;
  contact.mesh = mesh_id;
  contact.distance_m = point.getDistance();
  // normalWorldOnB points from B towards A.
  if (proxy_first) {
    contact.capsule = point.m_index0;
    contact.triangle = point.m_index1;
    contact.point_on_proxy_m = to_eigen(point.getPositionWorldOnA());
    contact.point_on_mesh_m = to_eigen(point.getPositionWorldOnB());
    contact.normal = to_eigen(point.m_normalWorldOnB);
  } else {
    contact.capsule = point.m_index1;
    contact.triangle = point.m_index0;
    contact.point_on_proxy_m = to_eigen(point.getPositionWorldOnB());
    contact.point_on_mesh_m = to_eigen(point.getPositionWorldOnA());
    contact.normal = -to_eigen(point.m_normalWorldOnB);
  }
  if (contact.triangle >= 0 && static_cast<std::size_t>(contact.triangle) < labels.size())
    contact.label = labels[static_cast<std::size_t>(contact.triangle)];
  if (contact.normal.squaredNorm() > 0.0) contact.normal.normalize();
  return contact;
}

// The proxy's points against one sensing mesh, from a one-off pair query (no persistent manifold).
struct SensingContacts : btCollisionWorld::ContactResultCallback {
  SensingContacts(const btCollisionObject* proxy_object, double report_distance_m, std::vector<RigidContact>& out)
      : proxy(proxy_object), contacts(out) {
    m_closestDistanceThreshold = static_cast<btScalar>(report_distance_m);
  }
  const btCollisionObject* proxy;
  std::vector<RigidContact>& contacts;
  std::int32_t mesh_id = -1;
  const std::vector<std::int32_t>* labels = nullptr;
  btScalar addSingleResult(btManifoldPoint& point, const btCollisionObjectWrapper* first, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    if (point.getDistance() > m_closestDistanceThreshold) return 0;
    static const std::vector<std::int32_t> no_labels;
    contacts.push_back(
        to_rigid_contact(point, first->getCollisionObject() == proxy, mesh_id, labels ? *labels : no_labels));
    return 0;
  }
};
}  // namespace

void RigidLayer::Impl::gather_contacts() {
  contacts.clear();
  // Refresh the persistent manifolds at the current poses (after the last substep's integration), then read the
  // proxy's points. Manifolds keep resting contacts (separation ~0), which an AABB-gated contactTest can miss.
  world->performDiscreteCollisionDetection();
  btDispatcher& pairs = *world->getDispatcher();
  for (int m = 0; m < pairs.getNumManifolds(); ++m) {
    const btPersistentManifold& manifold = *pairs.getManifoldByIndexInternal(m);
    const bool proxy_first = manifold.getBody0() == proxy.get();
    if (!proxy_first && manifold.getBody1() != proxy.get()) continue;
    const btCollisionObject* other = proxy_first ? manifold.getBody1() : manifold.getBody0();
    const int mesh_id = other->getUserIndex();
    if (mesh_id < 0) continue;
    const StaticMesh& mesh = *meshes[static_cast<std::size_t>(mesh_id)];
    for (int p = 0; p < manifold.getNumContacts(); ++p) {
      const btManifoldPoint& point = manifold.getContactPoint(p);
      if (point.getDistance() > settings.contact_report_distance_m) continue;
      contacts.push_back(to_rigid_contact(point, proxy_first, mesh_id, mesh.labels));
    }
  }
  SensingContacts sensing(proxy.get(), settings.contact_report_distance_m, contacts);
  for (const auto& mesh : meshes)
    if (mesh->role == MeshRole::sensing) {
      sensing.mesh_id = mesh->object->getUserIndex();
      sensing.labels = &mesh->labels;
      world->contactPairTest(proxy.get(), mesh->object.get(), sensing);
    }
  // Manifold order follows Bullet's pair cache; sort so the report is a function of the geometry alone.
  std::sort(contacts.begin(), contacts.end(), [](const RigidContact& a, const RigidContact& b) {
    if (a.mesh != b.mesh) return a.mesh < b.mesh;
    if (a.triangle != b.triangle) return a.triangle < b.triangle;
    if (a.capsule != b.capsule) return a.capsule < b.capsule;
    return a.distance_m < b.distance_m;
  });
  if (callback)
    for (const RigidContact& contact : contacts) callback(contact);
}

// The collision world from scratch: a new broadphase with the proxy and then every static object inserted in id
// order (the constructor's order), no pairs, manifolds or triangle caches, and the proxy's derived quantities
// (interpolation transform, world inertia) recomputed from its transform. What follows is then a function of the
// RigidLayerState and the meshes alone, whatever the world went through before. A handful of objects: microseconds.
void RigidLayer::Impl::rebuild_collision_world() {
  for (auto& mesh : meshes) world->removeCollisionObject(mesh->object.get());
  world->removeRigidBody(proxy.get());
  auto fresh = std::make_unique<btDbvtBroadphase>();
  world->setBroadphase(fresh.get());
  broadphase = std::move(fresh);
  const btTransform transform = proxy->getWorldTransform();
  const btVector3 linear = proxy->getLinearVelocity(), angular = proxy->getAngularVelocity();
  proxy->setCenterOfMassTransform(transform);
  motion_state->setWorldTransform(transform);
  proxy->setLinearVelocity(linear);
  proxy->setAngularVelocity(angular);
  proxy->setPushVelocity(btVector3(0, 0, 0));
  proxy->setTurnVelocity(btVector3(0, 0, 0));
  proxy->clearForces();
  world->addRigidBody(proxy.get());
  for (auto& mesh : meshes) {
    world->addCollisionObject(mesh->object.get(), btBroadphaseProxy::StaticFilter, collision_mask(mesh->role));
  }
}

void RigidLayer::Impl::apply_coupling(const Pose& target, const Eigen::Vector3d& target_velocity,
                                      const Eigen::Vector3d& target_angular_velocity) {
  const double omega = 2.0 * std::numbers::pi * settings.coupling.frequency_Hz;
  const double zeta = settings.coupling.damping_ratio;
  const Pose current = to_pose(proxy->getWorldTransform());
  const Eigen::Vector3d velocity = to_eigen(proxy->getLinearVelocity());
  const Eigen::Vector3d angular_velocity = to_eigen(proxy->getAngularVelocity());
  const double mass = settings.proxy_mass_kg;
  const Eigen::Vector3d force = mass * omega * omega * (target.position - current.position) +
                                2.0 * zeta * mass * omega * (target_velocity - velocity);
  // Angular spring scaled by the world inertia, so every axis has the same natural frequency.
  const btMatrix3x3& inverse_inertia = proxy->getInvInertiaTensorWorld();
  Eigen::Matrix3d inverse_inertia_world;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) inverse_inertia_world(r, c) = inverse_inertia[r][c];
  const Eigen::Vector3d angular_acceleration =
      omega * omega * rotation_vector(current.orientation, target.orientation) +
      2.0 * zeta * omega * (target_angular_velocity - angular_velocity);
  const Eigen::Vector3d torque = inverse_inertia_world.inverse() * angular_acceleration;
  proxy->applyCentralForce(to_bt(force));
  proxy->applyTorque(to_bt(torque));
}

RigidLayer::RigidLayer(std::vector<InstrumentCapsule> capsules, const RigidLayerSettings& settings,
                       const Pose& initial_pose)
    : impl_(std::make_unique<Impl>()) {
  if (capsules.empty()) throw eti::Error("rigid layer: the instrument needs at least one capsule");
  for (std::size_t i = 0; i < capsules.size(); ++i)
    if (!(capsules[i].radius_m > 0.0) || !(capsules[i].half_length_m >= 0.0) || !finite_pose(capsules[i].local_pose))
      throw eti::Error(
          fmt::format("rigid layer: capsule {} needs a positive radius, a non-negative half length and a "
                      "finite unit-quaternion pose",
                      i));
  if (!(settings.triangle_cache_slack_m >= 0.0) || !std::isfinite(settings.triangle_cache_slack_m))
    throw eti::Error("rigid layer: the triangle cache slack must be finite and >= 0");
  if (!(settings.fixed_step_s > 0.0) || !(settings.proxy_mass_kg > 0.0) || !(settings.coupling.frequency_Hz > 0.0) ||
      !(settings.coupling.damping_ratio >= 0.0))
    throw eti::Error("rigid layer: fixed step, proxy mass and coupling frequency must be positive");
  if (!finite_pose(initial_pose)) throw eti::Error("rigid layer: initial pose is not finite");
  Impl& m = *impl_;
  m.settings = settings;
  m.capsules = std::move(capsules);
  m.configuration = std::make_unique<btDefaultCollisionConfiguration>();
  m.dispatcher = std::make_unique<btCollisionDispatcher>(m.configuration.get());
  if (settings.closed_form_capsule_contacts)
    m.capsule_mesh = register_capsule_mesh_algorithm(*m.dispatcher, settings.triangle_cache_slack_m);
  m.broadphase = std::make_unique<btDbvtBroadphase>();
  m.solver = std::make_unique<btSequentialImpulseConstraintSolver>();
  m.world = std::make_unique<btDiscreteDynamicsWorld>(m.dispatcher.get(), m.broadphase.get(), m.solver.get(),
                                                      m.configuration.get());
  m.world->setGravity(btVector3(0, 0, 0));  // the proxy is held by the hand; only the spring and contacts act
  btContactSolverInfo& solver_info = m.world->getSolverInfo();
  solver_info.m_splitImpulse = 1;
  solver_info.m_splitImpulsePenetrationThreshold = -1e-4f;  // millimetre-scale contacts: always split impulses
  solver_info.m_numIterations = 20;

  m.compound = std::make_unique<btCompoundShape>();
  double smallest_radius = m.capsules.front().radius_m;
  for (const InstrumentCapsule& capsule : m.capsules) {
    auto shape = std::make_unique<btCapsuleShapeX>(static_cast<btScalar>(capsule.radius_m),
                                                   static_cast<btScalar>(2.0 * capsule.half_length_m));
    m.compound->addChildShape(to_bt(capsule.local_pose), shape.get());
    m.capsule_shapes.push_back(std::move(shape));
    smallest_radius = std::min(smallest_radius, capsule.radius_m);
  }
  btVector3 inertia(0, 0, 0);
  m.compound->calculateLocalInertia(static_cast<btScalar>(settings.proxy_mass_kg), inertia);
  m.motion_state = std::make_unique<btDefaultMotionState>(to_bt(initial_pose));
  btRigidBody::btRigidBodyConstructionInfo info(static_cast<btScalar>(settings.proxy_mass_kg), m.motion_state.get(),
                                                m.compound.get(), inertia);
  info.m_friction = 0.2f;
  m.proxy = std::make_unique<btRigidBody>(info);
  m.proxy->setUserIndex(proxy_user_index);
  m.proxy->setActivationState(DISABLE_DEACTIVATION);
  m.proxy->setCcdMotionThreshold(static_cast<btScalar>(0.5 * smallest_radius));
  m.proxy->setCcdSweptSphereRadius(static_cast<btScalar>(0.5 * smallest_radius));
  m.world->addRigidBody(m.proxy.get());

  m.track.kinematic_previous = m.track.kinematic_current = m.track.kinematic_target = initial_pose;
  m.track.last_non_colliding = initial_pose;
}

RigidLayer::~RigidLayer() = default;

std::int32_t RigidLayer::add_static_mesh(const eti::geometry::MeshData& data, MeshRole role, std::string name) {
  if (data.vertices.empty() || data.triangles.empty())
    throw eti::Error(fmt::format("rigid layer: mesh '{}' is empty", name));
  if (!data.triangle_labels.empty() && data.triangle_labels.size() != data.triangles.size())
    throw eti::Error(fmt::format("rigid layer: mesh '{}' has {} labels for {} triangles", name,
                                 data.triangle_labels.size(), data.triangles.size()));
  auto mesh = std::make_unique<StaticMesh>();
  mesh->name = std::move(name);
  mesh->role = role;
  mesh->labels = data.triangle_labels;
  const int vertex_count = static_cast<int>(data.vertices.size());
  for (const Eigen::Vector3d& v : data.vertices) {
    if (!v.allFinite()) throw eti::Error(fmt::format("rigid layer: mesh '{}' has a non-finite vertex", mesh->name));
    for (int k = 0; k < 3; ++k) mesh->vertices.push_back(static_cast<btScalar>(v[k]));
  }
  for (const Eigen::Vector3i& t : data.triangles)
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || t[k] >= vertex_count)
        throw eti::Error(fmt::format("rigid layer: mesh '{}' has a vertex index out of range", mesh->name));
      mesh->indices.push_back(t[k]);
    }
  mesh->mesh_interface = std::make_unique<btTriangleIndexVertexArray>(
      static_cast<int>(data.triangles.size()), mesh->indices.data(), static_cast<int>(3 * sizeof(int)), vertex_count,
      mesh->vertices.data(), static_cast<int>(3 * sizeof(btScalar)));
  mesh->shape = std::make_unique<RefittableMeshShape>(mesh->mesh_interface.get(), true);
  mesh->shape->setMargin(0.0f);
  mesh->shape->setUserIndex(0);
  btCollisionShape* shape = mesh->shape.get();
  return impl_->add_static_object(std::move(mesh), shape);
}

std::int32_t RigidLayer::add_static_capsules(const std::vector<Eigen::Vector3d>& polyline_m, double radius_m,
                                             MeshRole role, std::string name, std::int32_t label) {
  if (polyline_m.size() < 2) throw eti::Error(fmt::format("rigid layer: capsule chain '{}' needs two points", name));
  if (!(radius_m > 0.0) || !std::isfinite(radius_m))
    throw eti::Error(fmt::format("rigid layer: capsule chain '{}' needs a positive finite radius", name));
  auto body = std::make_unique<StaticMesh>();
  body->name = std::move(name);
  body->role = role;
  body->chain = std::make_unique<btCompoundShape>();
  body->chain_polyline_m = polyline_m;
  body->chain_radius_m = radius_m;
  for (std::size_t k = 0; k + 1 < polyline_m.size(); ++k) {
    const Eigen::Vector3d& a = polyline_m[k];
    const Eigen::Vector3d& b = polyline_m[k + 1];
    if (!a.allFinite() || !b.allFinite())
      throw eti::Error(fmt::format("rigid layer: capsule chain '{}' has a non-finite point", body->name));
    const double length_m = (b - a).norm();
    if (!(length_m > 0.0))
      throw eti::Error(fmt::format("rigid layer: capsule chain '{}' repeats point {}", body->name, k + 1));
    Pose segment;
    segment.position = 0.5 * (a + b);
    segment.orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), (b - a) / length_m);
    auto capsule = std::make_unique<btCapsuleShapeX>(static_cast<btScalar>(radius_m), static_cast<btScalar>(length_m));
    body->chain->addChildShape(to_bt(segment), capsule.get());
    body->chain_capsules.push_back(std::move(capsule));
    body->labels.push_back(label);
  }
  btCollisionShape* shape = body->chain.get();
  return impl_->add_static_object(std::move(body), shape);
}

namespace {
StaticMesh& mesh_at(std::vector<std::unique_ptr<StaticMesh>>& meshes, std::int32_t id) {
  if (id < 0 || static_cast<std::size_t>(id) >= meshes.size())
    throw eti::Error(fmt::format("rigid layer: no static mesh {}", id));
  return *meshes[static_cast<std::size_t>(id)];
}
}  // namespace

void RigidLayer::update_static_mesh_vertices(std::int32_t id, std::span<const Eigen::Vector3d> vertices_m) {
  StaticMesh& mesh = mesh_at(impl_->meshes, id);
  if (!mesh.shape)
    throw eti::Error(fmt::format("rigid layer: '{}' is a capsule chain: it moves by its pose only", mesh.name));
  if (vertices_m.size() * 3 != mesh.vertices.size())
    throw eti::Error(fmt::format("rigid layer: mesh '{}' has {} vertices, update has {}", mesh.name,
                                 mesh.vertices.size() / 3, vertices_m.size()));
  btVector3 lower(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT), upper = -lower;
  for (std::size_t i = 0; i < vertices_m.size(); ++i) {
    if (!vertices_m[i].allFinite())
      throw eti::Error(fmt::format("rigid layer: mesh '{}' update has a non-finite vertex {}", mesh.name, i));
    const btVector3 v = to_bt(vertices_m[i]);
    for (int k = 0; k < 3; ++k) mesh.vertices[3 * i + static_cast<std::size_t>(k)] = v[k];
    lower.setMin(v);
    upper.setMax(v);
  }
  // Refit re-quantizes the tree to the new bounds (padded so float rounding never clips a triangle); the padded
  // bounds are also the shape's local AABB (a superset of the exact one: the broadphase only gates pairs with it).
  const btVector3 pad(1e-4f, 1e-4f, 1e-4f);
  mesh.shape->refit_within(lower - pad, upper + pad);
  mesh.shape->setUserIndex(mesh.shape->getUserIndex() + 1);  // the vertices' version: pairs drop their triangle lists
  impl_->world->updateSingleAabb(mesh.object.get());
}

void RigidLayer::set_static_mesh_pose(std::int32_t id, const Pose& pose) {
  if (!finite_pose(pose)) throw eti::Error("rigid layer: static mesh pose is not finite");
  StaticMesh& mesh = mesh_at(impl_->meshes, id);
  mesh.object->setWorldTransform(to_bt(pose));
  impl_->world->updateSingleAabb(mesh.object.get());
}

std::size_t RigidLayer::static_mesh_count() const { return impl_->meshes.size(); }
const std::string& RigidLayer::static_mesh_name(std::int32_t id) const { return mesh_at(impl_->meshes, id).name; }

void RigidLayer::set_kinematic_target(const Pose& pose) {
  if (!finite_pose(pose)) throw eti::Error("rigid layer: kinematic pose is not finite");
  impl_->track.kinematic_target = pose;
}

void RigidLayer::step(double dt_s) {
  Impl& m = *impl_;
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) throw eti::Error("rigid layer: step needs a positive finite dt");
  const int substeps = std::max(1, static_cast<int>(std::lround(dt_s / m.settings.fixed_step_s)));
  const double h = m.settings.fixed_step_s;
  const double span_s = substeps * h;
  m.rebuild_collision_world();
  const Pose from = m.track.kinematic_current;
  const Pose to = m.track.kinematic_target;
  const Eigen::Vector3d velocity = (to.position - from.position) / span_s;
  const Eigen::Vector3d angular_velocity = rotation_vector(from.orientation, to.orientation) / span_s;
  for (int i = 1; i <= substeps; ++i) {
    const double alpha = static_cast<double>(i) / substeps;
    Pose target;
    target.position = from.position + alpha * (to.position - from.position);
    target.orientation = from.orientation.slerp(alpha, to.orientation).normalized();
    if (m.settings.mode == Coupling::direct) {
      m.proxy->setWorldTransform(to_bt(target));
      m.motion_state->setWorldTransform(to_bt(target));
      m.proxy->setLinearVelocity(to_bt(velocity));
      m.proxy->setAngularVelocity(to_bt(angular_velocity));
    } else {
      m.apply_coupling(target, velocity, angular_velocity);
      m.world->stepSimulation(static_cast<btScalar>(h), 0, static_cast<btScalar>(h));
    }
  }
  m.track.kinematic_previous = from;
  m.track.kinematic_current = to;
  m.track.kinematic_velocity_m_per_s = velocity;
  m.track.step_count += static_cast<std::uint64_t>(substeps);
  m.gather_contacts();
  if (max_blocking_penetration_m() <= m.settings.allowed_penetration_m) m.track.last_non_colliding = proxy_pose();
}

void RigidLayer::reset_proxy(const Pose& pose) {
  if (!finite_pose(pose)) throw eti::Error("rigid layer: proxy pose is not finite");
  Impl& m = *impl_;
  m.proxy->setWorldTransform(to_bt(pose));
  m.motion_state->setWorldTransform(to_bt(pose));
  m.proxy->setLinearVelocity(btVector3(0, 0, 0));
  m.proxy->setAngularVelocity(btVector3(0, 0, 0));
  m.proxy->clearForces();
  m.track.kinematic_previous = m.track.kinematic_current = m.track.kinematic_target = pose;
  m.track.kinematic_velocity_m_per_s.setZero();
  m.track.last_non_colliding = pose;
  m.gather_contacts();
}

RigidLayerState RigidLayer::state() const {
  const Impl& m = *impl_;
  RigidLayerState state;
  const btTransform& transform = m.proxy->getWorldTransform();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) state.proxy_transform[static_cast<std::size_t>(3 * r + c)] = transform.getBasis()[r][c];
  for (int k = 0; k < 3; ++k) {
    state.proxy_transform[static_cast<std::size_t>(9 + k)] = transform.getOrigin()[k];
    state.proxy_linear_velocity_m_per_s[static_cast<std::size_t>(k)] = m.proxy->getLinearVelocity()[k];
    state.proxy_angular_velocity_rad_per_s[static_cast<std::size_t>(k)] = m.proxy->getAngularVelocity()[k];
  }
  state.track = m.track;
  return state;
}

void RigidLayer::restore(const RigidLayerState& state) {
  Impl& m = *impl_;
  const auto& t = state.proxy_transform;
  const btMatrix3x3 basis(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8]);
  const btTransform transform(basis, btVector3(t[9], t[10], t[11]));
  const auto& v = state.proxy_linear_velocity_m_per_s;
  const auto& w = state.proxy_angular_velocity_rad_per_s;
  for (float value : t)
    if (!std::isfinite(value)) throw eti::Error("rigid layer: the restored proxy transform is not finite");
  m.proxy->setWorldTransform(transform);
  m.motion_state->setWorldTransform(transform);
  m.proxy->setLinearVelocity(btVector3(v[0], v[1], v[2]));
  m.proxy->setAngularVelocity(btVector3(w[0], w[1], w[2]));
  m.proxy->clearForces();
  m.track = state.track;
  m.contacts.clear();
}

const Pose& RigidLayer::kinematic_pose() const { return impl_->track.kinematic_current; }
Eigen::Vector3d RigidLayer::kinematic_linear_velocity_m_per_s() const {
  return impl_->track.kinematic_velocity_m_per_s;
}
Pose RigidLayer::proxy_pose() const { return to_pose(impl_->proxy->getWorldTransform()); }
Eigen::Vector3d RigidLayer::proxy_linear_velocity_m_per_s() const {
  return to_eigen(impl_->proxy->getLinearVelocity());
}
Eigen::Vector3d RigidLayer::proxy_angular_velocity_rad_per_s() const {
  return to_eigen(impl_->proxy->getAngularVelocity());
}
const Pose& RigidLayer::last_non_colliding_proxy_pose() const { return impl_->track.last_non_colliding; }

std::vector<InstrumentCapsule> RigidLayer::capsules_at(const Pose& instrument_pose) const {
  std::vector<InstrumentCapsule> placed = impl_->capsules;
  for (InstrumentCapsule& capsule : placed) capsule.local_pose = instrument_pose * capsule.local_pose;
  return placed;
}
const std::vector<InstrumentCapsule>& RigidLayer::capsules() const { return impl_->capsules; }
const std::vector<RigidContact>& RigidLayer::contacts() const { return impl_->contacts; }

double RigidLayer::max_blocking_penetration_m() const {
  double deepest = 0.0;
  for (const RigidContact& contact : impl_->contacts)
    if (impl_->meshes[static_cast<std::size_t>(contact.mesh)]->role == MeshRole::blocking)
      deepest = std::max(deepest, -contact.distance_m);
  return deepest;
}

void RigidLayer::set_contact_callback(std::function<void(const RigidContact&)> callback) {
  impl_->callback = std::move(callback);
}

std::optional<RigidRayHit> RigidLayer::ray_cast(const Eigen::Vector3d& origin_m, const Eigen::Vector3d& unit_direction,
                                                double max_distance_m, std::int32_t mesh_filter) const {
  if (!origin_m.allFinite() || !unit_direction.allFinite() || !(max_distance_m > 0.0) ||
      std::abs(unit_direction.norm() - 1.0) > 1e-6)
    throw eti::Error("rigid layer: ray cast needs a finite origin, a unit direction and a positive length");
  const btVector3 from = to_bt(origin_m);
  const btVector3 to = to_bt(origin_m + max_distance_m * unit_direction);
  TriangleRayCallback callback(from, to, mesh_filter, impl_->meshes);
  impl_->world->rayTest(from, to, callback);
  std::optional<RigidRayHit> nearest;
  if (callback.hasHit()) {
    RigidRayHit hit;
    hit.mesh = callback.m_collisionObject->getUserIndex();
    hit.triangle = callback.triangle;
    const StaticMesh& mesh = *impl_->meshes[static_cast<std::size_t>(hit.mesh)];
    if (hit.triangle >= 0 && static_cast<std::size_t>(hit.triangle) < mesh.labels.size())
      hit.label = mesh.labels[static_cast<std::size_t>(hit.triangle)];
    hit.point_m = to_eigen(callback.m_hitPointWorld);
    hit.normal = to_eigen(callback.m_hitNormalWorld).normalized();
    hit.distance_m = callback.m_closestHitFraction * max_distance_m;
    nearest = hit;
  }
  for (std::size_t id = 0; id < impl_->meshes.size(); ++id) {
    const StaticMesh& chain = *impl_->meshes[id];
    if (!chain.chain || (mesh_filter >= 0 && static_cast<std::size_t>(mesh_filter) != id)) continue;
    const Pose placed = to_pose(chain.object->getWorldTransform());
    for (std::size_t k = 0; k + 1 < chain.chain_polyline_m.size(); ++k) {
      const Eigen::Vector3d a = placed.apply(chain.chain_polyline_m[k]);
      const Eigen::Vector3d b = placed.apply(chain.chain_polyline_m[k + 1]);
      const std::optional<double> t = ray_capsule_entry(origin_m, unit_direction, a, b, chain.chain_radius_m);
      if (!t || *t > max_distance_m || (nearest && *t >= nearest->distance_m)) continue;
      RigidRayHit hit;
      hit.mesh = static_cast<std::int32_t>(id);
      hit.triangle = static_cast<std::int32_t>(k);
      hit.label = chain.labels[k];
      hit.distance_m = *t;
      hit.point_m = origin_m + *t * unit_direction;
      hit.normal = (hit.point_m - closest_segment_segment(hit.point_m, hit.point_m, a, b).on_second).normalized();
      nearest = hit;
    }
  }
  return nearest;
}

double RigidLayer::simulated_time_s() const {
  return static_cast<double>(impl_->track.step_count) * impl_->settings.fixed_step_s;
}
const RigidLayerSettings& RigidLayer::settings() const { return impl_->settings; }
}  // namespace eti::interaction
