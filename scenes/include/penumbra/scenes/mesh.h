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
#include <string_view>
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

struct MeshLoadOptions {
  /// Memory the load may take (assimp's and Penumbra's copies), bytes; 0 = the
  /// default limit (core/memory.h: defaultMemoryLimit()).
  std::uint64_t maxBytes = 0;
};

/// Loads OBJ, PLY (ASCII and binary), glTF and every other format assimp reads.
/// Throws InputError "<path>: <problem>" for a missing, unreadable, malformed or
/// non-finite mesh, or one that has no triangles; and, before assimp allocates
/// anything, for a PLY or OFF header whose counts the file cannot hold, a PLY whose
/// data does not follow its header (a list longer than the file or its line can
/// hold, a record with too few values, data that ends early, a face of more than 64
/// corners), or a load whose
/// estimated memory (estimateMeshLoadBytes, and for a PLY 64 bytes per face corner)
/// exceeds options.maxBytes. A PLY reaches assimp rewritten to the vertex and face
/// data Penumbra uses (scenes/src/ply_data.h), so that assimp reads only what was
/// checked.
LoadedMesh loadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

/// What a mesh file's header declares. The format is sniffed from the content, not
/// the extension (assimp picks its reader by content when the extension is
/// unknown, so PLY content named "x.dat" is read as PLY).
struct MeshHeader {
  /// One PLY property as declared: `property <type> <name>`, or `property list
  /// <countType> <type> <name>` (countType is empty for a scalar). Types are the
  /// header's own names (float, uchar, int32, ...).
  struct PlyProperty {
    std::string countType;
    std::string type;
    std::string name;
  };
  /// One PLY element (`element <name> <count>`) and its properties, in file order.
  struct PlyElement {
    std::string name;
    std::uint64_t count = 0;
    std::vector<PlyProperty> properties;
  };

  enum class Format { Other, Ply, Off } format = Format::Other;
  bool binary = false;             // PLY binary_little_endian / binary_big_endian
  bool bigEndian = false;          // PLY binary_big_endian
  std::vector<PlyElement> plyElements;  // PLY only: the layout the data must follow
  std::uint64_t vertices = 0;      // "element vertex N" / OFF's first count
  std::uint64_t faces = 0;         // "element face N" / OFF's second count
  std::uint64_t elements = 0;      // every declared element (PLY: all elements' counts)
  std::uint64_t minDataBytes = 0;  // the least the declared data can take in the file
  std::uint64_t headerBytes = 0;
  std::uint64_t headerLines = 0;   // PLY: '\n' characters in the header's bytes
};
/// Tokenises a PLY header (every line up to end_header, as tokens rather than line
/// prefixes, so spacing, comment lines and their number do not matter) or the start
/// of an OFF file, from the file's first bytes `head` (up to 1 MiB). Throws
/// InputError naming `name` for a malformed PLY or OFF header, or for declared
/// counts that need more than `fileSize` bytes. Other content is Format::Other.
MeshHeader inspectMeshHeader(std::string_view head, std::uint64_t fileSize, const std::string& name);
MeshHeader readMeshHeader(const std::filesystem::path& path);
/// Estimated peak memory of loading a mesh with this header and file size, bytes:
/// per declared element for PLY and OFF, a multiple of the file size otherwise
/// (factors measured with Debian 12's assimp, documented in mesh.cpp).
std::uint64_t estimateMeshLoadBytes(const MeshHeader& header, std::uint64_t fileSize);

/// Number of vertex records the file declares, read from the OBJ "v" lines or
/// the PLY/OFF header without parsing geometry. 0 for other formats. Used only to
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
