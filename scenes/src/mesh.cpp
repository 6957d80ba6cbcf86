#include "penumbra/scenes/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include <assimp/Importer.hpp>

#include "penumbra/core/error.h"
#include "penumbra/core/hash.h"

namespace penumbra {

namespace {

bool isDegenerate(const TriangleMesh& m, const glm::uvec3& t) {
  if (t.x == t.y || t.y == t.z || t.z == t.x) return true;
  // Exact zero test in double: float inputs make the products exact enough that
  // a nonzero cross product is never rounded to zero.
  const glm::dvec3 a(m.positions[t.x]), b(m.positions[t.y]), c(m.positions[t.z]);
  const glm::dvec3 n = glm::cross(b - a, c - a);
  return n.x == 0.0 && n.y == 0.0 && n.z == 0.0;
}

}  // namespace

bool isClosedManifold(const TriangleMesh& m) {
  // Sorted directed-edge lists instead of a map.
  struct P {
    float x, y, z;
    auto operator<=>(const P&) const = default;
  };
  std::vector<std::pair<P, P>> e;
  e.reserve(m.triangles.size() * 3);
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 a = m.positions[t[k]], b = m.positions[t[(k + 1) % 3]];
      e.push_back({{a.x, a.y, a.z}, {b.x, b.y, b.z}});
    }
  std::sort(e.begin(), e.end());
  for (std::size_t i = 1; i < e.size(); ++i)
    if (e[i] == e[i - 1]) return false;  // a directed edge used twice
  for (const auto& [a, b] : e)
    if (!std::binary_search(e.begin(), e.end(), std::pair<P, P>{b, a})) return false;
  return true;
}

std::uint64_t dropDegenerateTriangles(TriangleMesh& mesh) {
  const auto before = mesh.triangles.size();
  std::erase_if(mesh.triangles, [&](const glm::uvec3& t) { return isDegenerate(mesh, t); });
  return before - mesh.triangles.size();
}

std::uint64_t declaredVertexCount(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  std::ifstream in(path, std::ios::binary);
  if (!in) return 0;
  std::string line;
  std::uint64_t n = 0;
  if (ext == ".obj") {
    while (std::getline(in, line))
      if (line.size() > 2 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) ++n;
  } else if (ext == ".ply") {
    while (std::getline(in, line)) {
      if (line.rfind("element vertex", 0) == 0) {
        try {
          n = std::stoull(line.substr(14));
        } catch (const std::exception&) {
          n = 0;
        }
      }
      if (line.rfind("end_header", 0) == 0) break;
    }
  }
  return n;
}

namespace {

/// PLY and OFF headers declare element counts before any data. assimp trusts them
/// and reserves memory up front, so a corrupt count can exhaust memory before any
/// error is raised. Reject counts the file is too small to hold: every vertex
/// needs at least 6 bytes ("0 0 0\n", or 12 in binary) and every face at least 4.
void checkDeclaredCounts(const std::filesystem::path& path, std::uintmax_t fileSize) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  std::ifstream in(path, std::ios::binary);
  std::string line;
  long double needed = 0.0L;
  auto count = [&](const std::string& s) -> long double {
    try {
      return std::stold(s);
    } catch (const std::exception&) {
      return 0.0L;
    }
  };
  if (ext == ".ply") {
    for (int i = 0; i < 200 && std::getline(in, line); ++i) {
      if (line.rfind("element vertex", 0) == 0) needed += 6.0L * count(line.substr(14));
      if (line.rfind("element face", 0) == 0) needed += 4.0L * count(line.substr(12));
      if (line.rfind("end_header", 0) == 0) break;
    }
  } else if (ext == ".off") {
    bool sawMagic = false;
    for (int i = 0; i < 200 && std::getline(in, line); ++i) {
      if (line.empty() || line[0] == '#') continue;
      if (!sawMagic && line.find("OFF") != std::string::npos && line.find_first_of("0123456789") == std::string::npos) {
        sawMagic = true;
        continue;
      }
      std::istringstream ss(line);
      std::string nv, nf;
      ss >> nv >> nf;
      needed = 6.0L * count(nv) + 4.0L * count(nf);
      break;
    }
  }
  if (needed > static_cast<long double>(fileSize))
    fileError(path.string(), "", "malformed mesh: its header declares more vertices and faces than its ", fileSize,
               " bytes can hold");
}

}  // namespace

LoadedMesh loadMesh(const std::filesystem::path& path) {
  const std::string p = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fileError(p, "", "mesh file not found");
  if (!std::filesystem::is_regular_file(path, ec)) fileError(p, "", "mesh path is not a regular file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) fileError(p, "", "mesh file cannot be opened for reading");
    if (probe.peek() == std::ifstream::traits_type::eof()) fileError(p, "", "mesh file is empty");
  }
  checkDeclaredCounts(path, std::filesystem::file_size(path, ec));

  Assimp::Importer importer;
  // Points and lines are removed so only triangles (and polygons, triangulated)
  // remain. Normals are never generated: a mesh without them uses face normals.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices | aiProcess_SortByPType |
                         aiProcess_ValidateDataStructure;
  const aiScene* scene = nullptr;
  try {
    scene = importer.ReadFile(p, flags);
  } catch (const std::exception& e) {
    fileError(p, "", "malformed mesh: ", e.what());
  }
  if (!scene) {
    std::string why = importer.GetErrorString();
    std::replace(why.begin(), why.end(), '\n', ' ');
    fileError(p, "", "malformed or unsupported mesh: ", why.empty() ? "assimp could not read it" : why);
  }
  if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) fileError(p, "", "mesh file is incomplete (assimp flagged it)");

  LoadedMesh out;
  TriangleMesh& m = out.mesh;
  MeshInfo& info = out.info;
  info.path = p;
  info.submeshes = scene->mNumMeshes;
  {
    // The bytes assimp read, hashed in 1 MiB blocks (studies key their cells on it).
    std::ifstream bytes(path, std::ios::binary);
    std::vector<char> block(1 << 20);
    std::uint64_t h = kFnvOffset;
    while (bytes) {
      bytes.read(block.data(), static_cast<std::streamsize>(block.size()));
      h = fnv1a64(block.data(), static_cast<std::size_t>(bytes.gcount()), h);
    }
    info.contentHash = h;
  }

  std::size_t totalVerts = 0;
  bool anyNormals = false;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    totalVerts += scene->mMeshes[i]->mNumVertices;
    anyNormals = anyNormals || scene->mMeshes[i]->HasNormals();
  }

  m.positions.reserve(totalVerts);
  if (anyNormals) m.normals.reserve(totalVerts);
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh* am = scene->mMeshes[mi];
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& a = am->mVertices[v];
      if (!std::isfinite(a.x) || !std::isfinite(a.y) || !std::isfinite(a.z))
        fileError(p, "", "vertex ", v, " of submesh ", mi, " has a non-finite coordinate (", a.x, ", ", a.y,
                   ", ", a.z, ")");
      m.positions.emplace_back(a.x, a.y, a.z);
      if (anyNormals) {
        glm::vec3 n(0.0f);
        if (am->HasNormals()) {
          const aiVector3D& an = am->mNormals[v];
          n = glm::vec3(an.x, an.y, an.z);
          const float len = glm::length(n);
          // A zero or non-finite file normal falls back to the face normal.
          n = (std::isfinite(len) && len > 0.0f) ? n / len : glm::vec3(0.0f);
        }
        m.normals.push_back(n);
      }
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) {
        ++info.droppedNonTriangles;
        continue;
      }
      for (unsigned k = 0; k < 3; ++k)
        if (face.mIndices[k] >= am->mNumVertices)
          fileError(p, "", "face ", f, " of submesh ", mi, " references vertex ", face.mIndices[k], " but only ",
                     am->mNumVertices, " exist");
      m.triangles.emplace_back(base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]);
    }
  }
  info.droppedDegenerate = dropDegenerateTriangles(m);
  if (m.triangles.empty()) fileError(p, "", "mesh has no (non-degenerate) triangles");

  info.declaredVertices = declaredVertexCount(path);
  info.vertices = m.positions.size();
  info.triangles = m.triangles.size();
  info.hasNormals = anyNormals;
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, m.positions[t[k]]);
      hi = glm::max(hi, m.positions[t[k]]);
    }
  info.boundsMin = lo;
  info.boundsMax = hi;
  return out;
}

}  // namespace penumbra
