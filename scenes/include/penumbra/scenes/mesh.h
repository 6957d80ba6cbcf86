// Triangle meshes: the one geometry representation every other library consumes.
//
// Conventions
//  * Positions are in object space, in the mesh file's own units. The scene's
//    per-object transform maps them to world space (right-handed, +y up).
//  * Triangles index `positions`. Winding is kept as in the file; Penumbra never
//    relies on it except for optional back-face culling (counter-clockwise seen
//    from the front, as in OpenGL and most mesh files).
//  * `normals` is either empty or has one unit normal per position. A vertex
//    whose source mesh had no normals stores (0,0,0); consumers then use the
//    geometric (face) normal, see ViewSample in raster/view_samples.h.
//  * Zero-area triangles (exactly collinear corners, or a repeated index) are
//    dropped at load time and counted in MeshInfo::droppedDegenerate.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace penumbra {

struct TriangleMesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;    // empty, or positions.size() entries
  std::vector<glm::uvec3> triangles;  // indices into positions
  /// Closed and consistently wound (isClosedManifold), as set by the scene loader
  /// for every object mesh. false is always safe: it only disables optimisations
  /// that need a closed surface (afsm's back-face skip).
  bool closed = false;

  [[nodiscard]] bool hasNormals() const { return !normals.empty(); }
};

/// What a mesh load found, for the CLI's report and for stats.json.
struct MeshInfo {
  std::string path;
  std::uint64_t declaredVertices = 0;   // vertex records in the file ("v" lines / PLY element count)
  std::uint64_t vertices = 0;           // vertices after assimp's welding; unused ones are gone
  std::uint64_t triangles = 0;          // triangles kept
  std::uint64_t droppedDegenerate = 0;  // zero-area triangles removed
  std::uint64_t droppedNonTriangles = 0;  // point and line primitives ignored
  std::uint32_t submeshes = 0;
  bool hasNormals = false;
  glm::vec3 boundsMin{0.0f}, boundsMax{0.0f};  // object-space bounds of kept geometry
  std::uint64_t contentHash = 0;  // FNV-1a 64 of the file's bytes (studies key their cells on it)
};

struct LoadedMesh {
  TriangleMesh mesh;
  MeshInfo info;
};

/// Loads OBJ, PLY (ASCII and binary), glTF and every other format assimp reads.
/// Throws InputError "<path>: <problem>" for a missing, unreadable, malformed or
/// non-finite mesh, or one that has no triangles.
LoadedMesh loadMesh(const std::filesystem::path& path);

/// Number of vertex records the file declares, read from the OBJ "v" lines or
/// the PLY header without parsing geometry. 0 for other formats. Used only to
/// report counts that match the mesh README; geometry always comes from assimp.
std::uint64_t declaredVertexCount(const std::filesystem::path& path);

/// True when the mesh is closed and consistently wound: on positions compared
/// exactly (so duplicated vertices count as one), every directed edge occurs once
/// and so does its reverse. Then a segment from outside to any point enters the
/// solid through a triangle facing that point.
bool isClosedManifold(const TriangleMesh& mesh);

/// Removes zero-area triangles in place; returns how many were removed.
std::uint64_t dropDegenerateTriangles(TriangleMesh& mesh);

}  // namespace penumbra
