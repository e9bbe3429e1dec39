#pragma once

#include "uvbrush/mesh/tri_mesh.h"

#include <string>

namespace uvbrush {

/// Axis-aligned cube [-1, 1]^3, each face an n x n grid of quads split into two triangles,
/// shared edges welded: 6 n^2 + 2 vertices, 12 n^2 faces (n = 30: the seed thesis's Cube,
/// 5402 vertices, 10800 faces). Throws InvalidInput unless 1 <= n <= 2000.
TriMesh generate_cube(int n);

/// Torus (genus 1), major radius 1, minor radius 0.35, n x n/2 quads (n >= 3), triangulated.
TriMesh generate_torus(int n);

/// Unit sphere: an octahedron with each face split into n^2 triangles, projected to the sphere
/// (4 n^2 + 2 vertices, 8 n^2 faces).
TriMesh generate_sphere(int n);

/// Planar unit-square grid [0,1]^2 at z = 0 with n x n quads (an open disk).
TriMesh generate_grid(int n);

/// A closed surface of genus `genus` (1..200): a slab one cell thick of (2 genus + 1) x 3 unit
/// cells with a square hole through every other cell of the middle row; each cell face is an
/// n x n quad grid, triangulated (a polycube: sharp edges, flat faces, long and thin).
TriMesh generate_holes(int genus, int n);

/// Each face split into four at its edge midpoints (shared midpoints welded; the input vertices
/// keep their indices): the shape stays the same, a closed manifold stays closed with its genus.
TriMesh midpoint_subdivide(const TriMesh& mesh);

/// The built-in shapes by name: "cube", "torus", "sphere", "grid" or "holes" (of `genus`) (the
/// CLI's `generate`, the bindings). Throws InvalidInput on another name or a bad n.
inline constexpr int kDefaultShapeResolution = 30;  ///< the thesis's Cube at n = 30
inline constexpr int kDefaultShapeGenus = 3;        ///< of "holes"
inline constexpr int kMaxShapeGenus = 200;
TriMesh generate_shape(const std::string& shape, int n = kDefaultShapeResolution, int genus = kDefaultShapeGenus);

}  // namespace uvbrush
