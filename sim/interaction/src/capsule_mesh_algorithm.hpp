#pragma once
// A Bullet collision algorithm for a capsule against a triangle mesh in closed form (private to the rigid layer).
//
// Bullet's default path for a convex shape against a concave mesh builds a temporary triangle shape, finds and
// allocates a convex-convex algorithm and runs GJK (EPA when the cores meet) for every triangle the convex's box
// touches, in each of the ~17 substeps of a frame: with the blade deep in the mouth that was most of the rigid layer,
// and at this millimetre scale GJK's answers are off by up to the penetration depth. A capsule is a segment swept by
// a sphere, so its closest points to a triangle are the segment's, found exactly by a few dot products
// (segment_triangle.hpp): normal from the triangle towards the capsule's core, depth = distance - radius, the point
// on the triangle, as GJK would report them. Manifolds, shape identifiers and the solver stay Bullet's.
//
// Each pair also keeps the list of triangles near its capsule (within reach plus a slack) and reuses it while
// neither end of the capsule's core has moved more than the slack in the mesh's frame and the mesh's vertices are
// unchanged (the shape's user index counts vertex updates): the substeps then skip the BVH and the triangles far
// from the core, and the contacts are those of a full query bit for bit.
#include <BulletCollision/CollisionDispatch/btCollisionCreateFunc.h>

#include <memory>

class btCollisionDispatcher;

namespace eti::interaction {
/// The registered create functions; they must outlive every use of the dispatcher.
struct CapsuleMeshAlgorithms {
  std::unique_ptr<btCollisionAlgorithmCreateFunc> capsule_first, mesh_first;
};

/// Registers the closed-form capsule-vs-triangle-mesh algorithm with `dispatcher` for contacts and closest-point
/// queries, both argument orders. `cache_slack_m` > 0 keeps per-pair lists of nearby triangles (0: a BVH query in
/// every call).
CapsuleMeshAlgorithms register_capsule_mesh_algorithm(btCollisionDispatcher& dispatcher, double cache_slack_m);
}  // namespace eti::interaction
