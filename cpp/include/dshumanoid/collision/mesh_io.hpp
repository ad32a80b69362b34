#pragma once
// Triangle meshes for collision geometry: an STL reader (binary and ASCII) and a 3D convex hull.
//
// icub-models ships binary STL in millimetres with URDF scale 0.001; read_stl applies the scale,
// so the returned vertices are in metres (in the mesh's own frame, i.e. the URDF <collision>
// origin frame). Every failure throws std::invalid_argument naming the file.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace dshumanoid {

/// Indexed triangle mesh. Triangles are index triples into `vertices`; for a closed surface
/// (and for convex_hull's output) they are counter-clockwise seen from outside.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;      // (n) [m]
  std::vector<std::array<int, 3>> triangles;  // (m) indices into vertices
};

/// Reads a binary or ASCII STL file; scale multiplies each axis (URDF <mesh scale>).
/// Binary is recognised by its size (84 + 50 * triangle count), whatever its 80-byte header
/// says (some exporters start binary headers with "solid"); otherwise the file must be ASCII
/// ("solid ... facet normal ... outer loop vertex x y z ... endsolid").
/// Exact duplicate vertices (same float coordinates) are merged. Throws std::invalid_argument
/// naming the file when it is missing, unreadable, a directory, truncated (binary: fewer bytes
/// than the header's triangle count needs), malformed ASCII (naming the line), or contains a
/// NaN/Inf coordinate.
TriangleMesh read_stl(const std::string& path, const Eigen::Vector3d& scale = Eigen::Vector3d::Ones());

/// Convex hull of a point set (quickhull). The hull's vertices are exact copies of input points
/// (no new points), its triangles are counter-clockwise seen from outside, and every input point
/// lies inside or on it: the combinatorics use exact orientation tests (points snapped to a grid
/// of 2^-33 of the point cloud's extent, signs evaluated in 128-bit integers), so coplanar and
/// duplicate points cannot break the topology; coplanar facets stay triangulated.
/// Throws std::invalid_argument when the points do not span 3D (fewer than 4 points, or all
/// collinear/coplanar at that resolution) or contain NaN/Inf; `what` names the input in errors.
TriangleMesh convex_hull(const std::vector<Eigen::Vector3d>& points, const std::string& what = "point set");

/// Conservative simplification of a convex hull (e.g. convex_hull's output): the polytope cut by
/// supporting planes of the hull, chosen greedily — start from the 14 planes of the axes and
/// diagonals, then repeatedly add the hull facet plane that the most protruding polytope vertex
/// violates — until no vertex lies more than `tolerance` [m] outside any hull facet plane, or
/// `max_planes` planes are used. The result contains the hull (so every point it contains), is
/// convex with outward triangles, and has far fewer vertices (GJK support cost is linear in
/// them). tolerance <= 0 returns the hull unchanged. `max_error`, when given, receives the
/// largest facet-plane offset of the result's vertices from the hull [m].
TriangleMesh bounding_polytope(const TriangleMesh& hull, double tolerance, int max_planes = 128,
                               double* max_error = nullptr, const std::string& what = "hull");

/// Volume enclosed by a closed, outward-oriented triangle mesh [m^3] (divergence theorem).
double mesh_volume(const TriangleMesh& mesh);

}  // namespace dshumanoid
