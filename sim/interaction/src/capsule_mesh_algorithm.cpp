#include "capsule_mesh_algorithm.hpp"

#include <BulletCollision/CollisionDispatch/btActivatingCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCollisionCreateFunc.h>
#include <btBulletCollisionCommon.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <new>
#include <vector>

#include "eti/interaction/segment_triangle.hpp"

namespace eti::interaction {
namespace {
Eigen::Vector3d to_eigen(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btVector3 to_bt(const Eigen::Vector3d& v) {
  return {static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()), static_cast<btScalar>(v.z())};
}

// Below this separation of the cores (0.1 um, ~10x float resolution at the head's size) the direction between the
// closest points is noise; the triangle's face normal is used instead.
constexpr double touching_cores_m = 1e-7;

// One triangle's contact in the mesh's frame: normal from the triangle towards the capsule, signed distance of the
// capsule's surface (< 0 penetrating), and the point on the triangle. False when the triangle has nothing to say.
struct LocalContact {
  Eigen::Vector3d normal;
  Eigen::Vector3d on_triangle;
  double distance_m;
};

bool triangle_contact(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius_m, const Eigen::Vector3d& a,
                      const Eigen::Vector3d& b, const Eigen::Vector3d& c, LocalContact& out) {
  const SegmentTriangleClosest closest = closest_segment_triangle(p0, p1, a, b, c);
  if (closest.distance_m > touching_cores_m && !closest.crosses) {
    out.normal = (closest.on_segment - closest.on_triangle) / closest.distance_m;
    out.on_triangle = closest.on_triangle;
    out.distance_m = closest.distance_m - radius_m;
    return true;
  }
  // The core meets the triangle: push out along the face normal, to whichever side needs the shorter move (a
  // triangle has no inside; EPA would answer the same for a segment piercing a large face).
  const Eigen::Vector3d face = (b - a).cross(c - a);
  const double area2 = face.norm();
  if (!(area2 > 0.0)) return false;  // a zero-area triangle: its neighbours answer
  const Eigen::Vector3d n = face / area2;
  const double s0 = n.dot(p0 - a), s1 = n.dot(p1 - a);
  const double push_along = std::max(0.0, -std::min(s0, s1));
  const double push_against = std::max(0.0, std::max(s0, s1));
  const bool along = push_along <= push_against;
  out.normal = along ? n : Eigen::Vector3d(-n);
  const Eigen::Vector3d& deepest = along ? (s0 <= s1 ? p0 : p1) : (s0 >= s1 ? p0 : p1);
  out.on_triangle = deepest - n * n.dot(deepest - a);
  out.distance_m = -(along ? push_along : push_against) - radius_m;
  return true;
}

// A triangle as the BVH handed it over, in the mesh's frame, with the sphere that bounds it.
struct NearbyTriangle {
  Eigen::Vector3d a, b, c, centre;
  double bound_m;
  int part, index;
};
NearbyTriangle nearby_triangle(const btVector3* triangle, int part, int index) {
  NearbyTriangle t{to_eigen(triangle[0]), to_eigen(triangle[1]), to_eigen(triangle[2]), {}, 0.0, part, index};
  t.centre = (t.a + t.b + t.c) / 3.0;
  t.bound_m = std::sqrt(
      std::max({(t.a - t.centre).squaredNorm(), (t.b - t.centre).squaredNorm(), (t.c - t.centre).squaredNorm()}));
  return t;
}
double point_segment_distance_m(const Eigen::Vector3d& point, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
  const Eigen::Vector3d axis = p1 - p0;
  const double length_sq = axis.squaredNorm();
  const double along = length_sq > 0.0 ? std::clamp((point - p0).dot(axis) / length_sq, 0.0, 1.0) : 0.0;
  return (point - (p0 + along * axis)).norm();
}

// The capsule's core in the mesh's frame and what it reports: contacts up to report_m beyond its surface.
struct CoreSegment {
  Eigen::Vector3d p0, p1;
  double radius_m, report_m;
};

// The contact of one triangle, added to the result in Bullet's convex-concave conventions.
void add_triangle_contact(const CoreSegment& core, const NearbyTriangle& t, const btTransform& mesh_to_world,
                          const btCollisionObject* mesh_object, btManifoldResult& result) {
  // Most triangles near the capsule's box are far from its core (a long blade at an angle has a big box): the
  // bounding sphere against the segment rejects them before the exact test.
  if (point_segment_distance_m(t.centre, core.p0, core.p1) > t.bound_m + core.radius_m + core.report_m) return;
  LocalContact contact;
  if (!triangle_contact(core.p0, core.p1, core.radius_m, t.a, t.b, t.c, contact) || contact.distance_m > core.report_m)
    return;
  // Shape identifiers go with the mesh's side of the result, as Bullet's convex-concave callback sets them.
  if (result.getBody0Internal() == mesh_object)
    result.setShapeIdentifiersA(t.part, t.index);
  else
    result.setShapeIdentifiersB(t.part, t.index);
  // Manifold convention (bodies capsule, mesh): the normal on B (the mesh) points towards A, the point is on B.
  result.addContactPoint(mesh_to_world.getBasis() * to_bt(contact.normal), mesh_to_world * to_bt(contact.on_triangle),
                         static_cast<btScalar>(contact.distance_m));
}

// Collects, in the BVH's order, the triangles within `reach_m` of a segment (exact distance, float-safe margin).
class CollectNearby final : public btTriangleCallback {
 public:
  CollectNearby(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double reach_m, std::vector<NearbyTriangle>& out)
      : p0_(p0), p1_(p1), reach_m_(reach_m), out_(out) {}
  void processTriangle(btVector3* triangle, int part, int index) override {
    const NearbyTriangle t = nearby_triangle(triangle, part, index);
    if (point_segment_distance_m(t.centre, p0_, p1_) > t.bound_m + reach_m_) return;
    if (closest_segment_triangle(p0_, p1_, t.a, t.b, t.c).distance_m > reach_m_) return;
    out_.push_back(t);
  }

 private:
  Eigen::Vector3d p0_, p1_;
  double reach_m_;
  std::vector<NearbyTriangle>& out_;
};

// Every triangle of the BVH query, straight to the result (no cache).
class ContactEach final : public btTriangleCallback {
 public:
  ContactEach(const CoreSegment& core, const btTransform& mesh_to_world, const btCollisionObject* mesh_object,
              btManifoldResult& result)
      : core_(core), mesh_to_world_(mesh_to_world), mesh_object_(mesh_object), result_(result) {}
  void processTriangle(btVector3* triangle, int part, int index) override {
    add_triangle_contact(core_, nearby_triangle(triangle, part, index), mesh_to_world_, mesh_object_, result_);
  }

 private:
  CoreSegment core_;
  btTransform mesh_to_world_;
  const btCollisionObject* mesh_object_;
  btManifoldResult& result_;
};

void query_box(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double reach_m, btVector3& lower,
               btVector3& upper) {
  const auto reach = static_cast<btScalar>(reach_m);
  lower = to_bt(p0);
  upper = lower;
  lower.setMin(to_bt(p1));
  upper.setMax(to_bt(p1));
  lower -= btVector3(reach, reach, reach);
  upper += btVector3(reach, reach, reach);
}

class CapsuleMeshAlgorithm final : public btActivatingCollisionAlgorithm {
 public:
  CapsuleMeshAlgorithm(const btCollisionAlgorithmConstructionInfo& info, const btCollisionObjectWrapper* body0,
                       const btCollisionObjectWrapper* body1, bool swapped, double slack_m)
      : btActivatingCollisionAlgorithm(info, body0, body1), swapped_(swapped), slack_m_(slack_m) {
    const btCollisionObjectWrapper* capsule = swapped ? body1 : body0;
    const btCollisionObjectWrapper* mesh = swapped ? body0 : body1;
    manifold_ = m_dispatcher->getNewManifold(capsule->getCollisionObject(), mesh->getCollisionObject());
  }
  ~CapsuleMeshAlgorithm() override {
    m_dispatcher->clearManifold(manifold_);
    m_dispatcher->releaseManifold(manifold_);
  }
  CapsuleMeshAlgorithm(const CapsuleMeshAlgorithm&) = delete;
  CapsuleMeshAlgorithm& operator=(const CapsuleMeshAlgorithm&) = delete;

  void processCollision(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                        const btDispatcherInfo&, btManifoldResult* result) override {
    const btCollisionObjectWrapper* capsule_wrap = swapped_ ? body1 : body0;
    const btCollisionObjectWrapper* mesh_wrap = swapped_ ? body0 : body1;
    const auto& capsule = static_cast<const btCapsuleShape&>(*capsule_wrap->getCollisionShape());
    const auto& mesh = static_cast<const btConcaveShape&>(*mesh_wrap->getCollisionShape());
    result->setPersistentManifold(manifold_);
    manifold_->setBodies(capsule_wrap->getCollisionObject(), mesh_wrap->getCollisionObject());

    // The capsule's core segment in the mesh's frame.
    const btTransform capsule_in_mesh = mesh_wrap->getWorldTransform().inverse() * capsule_wrap->getWorldTransform();
    btVector3 half_axis(0, 0, 0);
    half_axis[capsule.getUpAxis()] = capsule.getHalfHeight();
    CoreSegment core;
    core.p0 = to_eigen(capsule_in_mesh * -half_axis);
    core.p1 = to_eigen(capsule_in_mesh * half_axis);
    core.radius_m = capsule.getRadius() + mesh.getMargin();
    // Report what Bullet's manifold keeps (up to its breaking threshold), or a closest-point query's reach.
    core.report_m = manifold_->getContactBreakingThreshold() + result->m_closestPointDistanceThreshold;
    const btTransform& mesh_to_world = mesh_wrap->getWorldTransform();
    const btCollisionObject* mesh_object = mesh_wrap->getCollisionObject();

    // A pair query (closest points) is made once and dropped: only the world's persistent pairs keep lists.
    if (slack_m_ > 0.0 && result->m_closestPointDistanceThreshold == 0) {
      // The triangles near where the core was when the list was made serve while neither end has moved more than
      // the slack since (then no point of the segment has): any triangle within reach now is on the list, which
      // keeps the BVH's order, so the contacts are those of a full query, bit for bit.
      const double reach_m = core.radius_m + core.report_m;
      const bool stale = !cache_valid_ || mesh.getUserIndex() != cache_mesh_version_ ||
                         (core.p0 - cache_p0_).norm() > slack_m_ || (core.p1 - cache_p1_).norm() > slack_m_ ||
                         reach_m != cache_reach_m_;
      if (stale) rebuild_list(mesh, core, reach_m);
      for (const TriangleGroup& group : groups_) {
        if (point_segment_distance_m(group.centre, core.p0, core.p1) > group.bound_m + reach_m) continue;
        for (std::size_t t = group.begin; t < group.end; ++t)
          add_triangle_contact(core, cache_[t], mesh_to_world, mesh_object, *result);
      }
    } else {
      ContactEach each(core, mesh_to_world, mesh_object, *result);
      btVector3 lower, upper;
      query_box(core.p0, core.p1, core.radius_m + core.report_m, lower, upper);
      mesh.processAllTriangles(&each, lower, upper);
    }
    result->refreshContactPoints();
  }

  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1;  // the world's CCD sweeps the proxy itself; dispatch is never continuous here
  }
  void getAllContactManifolds(btManifoldArray& manifolds) override { manifolds.push_back(manifold_); }

 private:
  // Consecutive listed triangles (the BVH's order keeps them close together) under one bounding sphere: a fine mesh
  // (the upper gums' triangles are 0.3 mm) puts thousands of triangles within the slack of a blade.
  struct TriangleGroup {
    std::size_t begin, end;
    Eigen::Vector3d centre;
    double bound_m;
  };
  static constexpr std::size_t group_size = 16;

  void rebuild_list(const btConcaveShape& mesh, const CoreSegment& core, double reach_m) {
    cache_.clear();
    groups_.clear();
    cache_p0_ = core.p0;
    cache_p1_ = core.p1;
    cache_reach_m_ = reach_m;
    cache_mesh_version_ = mesh.getUserIndex();
    cache_valid_ = true;
    // 1 um on top of the slack covers the rounding of the float vertices' distances.
    const double list_reach_m = reach_m + slack_m_ + 1e-6;
    CollectNearby collect(core.p0, core.p1, list_reach_m, cache_);
    btVector3 lower, upper;
    query_box(core.p0, core.p1, list_reach_m, lower, upper);
    mesh.processAllTriangles(&collect, lower, upper);
    for (std::size_t begin = 0; begin < cache_.size(); begin += group_size) {
      TriangleGroup group{begin, std::min(cache_.size(), begin + group_size), Eigen::Vector3d::Zero(), 0.0};
      for (std::size_t t = group.begin; t < group.end; ++t) group.centre += cache_[t].centre;
      group.centre /= static_cast<double>(group.end - group.begin);
      for (std::size_t t = group.begin; t < group.end; ++t)
        group.bound_m = std::max(group.bound_m, (cache_[t].centre - group.centre).norm() + cache_[t].bound_m);
      groups_.push_back(group);
    }
  }

  bool swapped_;
  double slack_m_;
  btPersistentManifold* manifold_ = nullptr;
  bool cache_valid_ = false;
  int cache_mesh_version_ = 0;
  Eigen::Vector3d cache_p0_ = Eigen::Vector3d::Zero(), cache_p1_ = Eigen::Vector3d::Zero();
  double cache_reach_m_ = 0.0;
  std::vector<NearbyTriangle> cache_;
  std::vector<TriangleGroup> groups_;
};

class CreateCapsuleMesh final : public btCollisionAlgorithmCreateFunc {
 public:
  CreateCapsuleMesh(bool swapped, double slack_m) : slack_m_(slack_m) { m_swapped = swapped; }
  btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& info,
                                                 const btCollisionObjectWrapper* body0,
                                                 const btCollisionObjectWrapper* body1) override {
    // Bullet owns algorithms in its pool: it calls the destructor and frees the memory (placement new is its API).
    void* memory = info.m_dispatcher1->allocateCollisionAlgorithm(sizeof(CapsuleMeshAlgorithm));
    return ::new (memory) CapsuleMeshAlgorithm(info, body0, body1, m_swapped, slack_m_);
  }

 private:
  double slack_m_;
};
}  // namespace

CapsuleMeshAlgorithms register_capsule_mesh_algorithm(btCollisionDispatcher& dispatcher, double cache_slack_m) {
  CapsuleMeshAlgorithms created;
  created.capsule_first = std::make_unique<CreateCapsuleMesh>(false, cache_slack_m);
  created.mesh_first = std::make_unique<CreateCapsuleMesh>(true, cache_slack_m);
  for (int kind = 0; kind < 2; ++kind) {
    auto add = kind == 0 ? &btCollisionDispatcher::registerCollisionCreateFunc
                         : &btCollisionDispatcher::registerClosestPointsCreateFunc;
    (dispatcher.*add)(CAPSULE_SHAPE_PROXYTYPE, TRIANGLE_MESH_SHAPE_PROXYTYPE, created.capsule_first.get());
    (dispatcher.*add)(TRIANGLE_MESH_SHAPE_PROXYTYPE, CAPSULE_SHAPE_PROXYTYPE, created.mesh_first.get());
  }
  return created;
}
}  // namespace eti::interaction
