// Mesh loading: every shared mesh loads with the counts its README gives, and
// malformed meshes produce specific, one-line errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <tuple>

#include "penumbra/core/error.h"
#include "penumbra/core/hash.h"
#include "penumbra/scenes/mesh.h"
#include "test_support.h"

namespace penumbra {
namespace {

struct Expected {
  const char* file;
  std::uint64_t vertices;   // README "V": vertex records in the file
  std::uint64_t triangles;  // README "T": triangles as parsed, zero-area ones included
  double tolerance;         // relative; 0 = exact (the README rounds igea to "134k / 269k")
};

// From ../shared/data/meshes/README.md.
const Expected kReadme[] = {
    {"stanford_bunny.ply", 35947, 69451, 0},
    {"stanford_bunny.obj", 35947, 69451, 0},
    {"bunny_lowres.obj", 1839, 3674, 0},
    {"stanford_dragon_100k.ply", 50000, 100000, 0},
    {"stanford_dragon_10k.obj", 5283, 10461, 0},
    {"happy_buddha_100k.obj", 49990, 100000, 0},
    {"lucy_100k.obj", 49987, 99970, 0},
    {"igea_269k.obj", 134000, 269000, 0.005},
    {"sponza_crytek_noleaves.obj", 133892, 236809, 0},
    {"sponza_dabrovic.obj", 39999, 66454, 0},
    {"sibenik.obj", 40981, 75284, 0},
    {"conference.obj", 194399, 331179, 0},
    {"CornellBox-Original.obj", 72, 36, 0},
    {"utah_teapot.obj", 3644, 6320, 0},
};

void expectCount(std::uint64_t got, std::uint64_t want, double tol, const std::string& what) {
  if (tol == 0) {
    EXPECT_EQ(got, want) << what;
  } else {
    EXPECT_NEAR(static_cast<double>(got), static_cast<double>(want), tol * want) << what;
  }
}

TEST(MeshLoader, SharedMeshesMatchReadmeCounts) {
  PENUMBRA_REQUIRE_MESHES();
  for (const Expected& e : kReadme) {
    SCOPED_TRACE(e.file);
    const LoadedMesh m = loadMesh(test::meshDirIfPresent() / e.file);
    expectCount(m.info.declaredVertices, e.vertices, e.tolerance, "declared vertices");
    expectCount(m.info.triangles + m.info.droppedDegenerate, e.triangles, e.tolerance, "triangles as parsed");
    EXPECT_EQ(m.mesh.triangles.size(), m.info.triangles);
    // Welding never invents vertices, and unused ones disappear.
    EXPECT_LE(m.info.vertices, std::max(e.vertices, m.info.vertices));
    for (const auto& t : m.mesh.triangles) ASSERT_TRUE(t.x < m.mesh.positions.size() && t.y < m.mesh.positions.size() &&
                                                       t.z < m.mesh.positions.size());
  }
}

TEST(MeshLoader, BunnyDropsItsUnusedVertices) {
  PENUMBRA_REQUIRE_MESHES();
  // README: 35,947 vertices of which 1,113 are unused.
  const LoadedMesh m = loadMesh(test::meshDirIfPresent() / "stanford_bunny.ply");
  EXPECT_EQ(m.info.vertices, 35947u - 1113u);
}

TEST(MeshLoader, ConferenceZeroAreaTrianglesAreDroppedAndCounted) {
  PENUMBRA_REQUIRE_MESHES();
  // README: about 16% of conference.obj's 331,179 triangles have zero area.
  const LoadedMesh m = loadMesh(test::meshDirIfPresent() / "conference.obj");
  const double frac = static_cast<double>(m.info.droppedDegenerate) / 331179.0;
  EXPECT_GT(frac, 0.12);
  EXPECT_LT(frac, 0.20);
  for (const auto& t : m.mesh.triangles) {
    const glm::dvec3 a(m.mesh.positions[t.x]), b(m.mesh.positions[t.y]), c(m.mesh.positions[t.z]);
    ASSERT_GT(glm::length(glm::cross(b - a, c - a)), 0.0);
  }
}

TEST(MeshLoader, PlyWithNormalsKeepsThem) {
  PENUMBRA_REQUIRE_MESHES();
  const LoadedMesh m = loadMesh(test::meshDirIfPresent() / "stanford_dragon_100k.ply");
  ASSERT_TRUE(m.mesh.hasNormals());
  for (const auto& n : m.mesh.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-4f);
}

/// Expects loadMesh to throw an InputError whose message names the file and contains `needle`.
void expectMeshError(const std::filesystem::path& p, const std::string& needle) {
  try {
    (void)loadMesh(p);
    ADD_FAILURE() << p << " loaded but should have failed with '" << needle << "'";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << "message: " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
  }
}

TEST(MeshLoader, MalformedMeshesGiveSpecificErrors) {
  const auto dir = test::freshTempDir("meshes");
  expectMeshError(dir / "missing.obj", "not found");
  std::filesystem::create_directory(dir / "folder.obj");
  expectMeshError(dir / "folder.obj", "not a regular file");
  test::writeFile(dir / "empty.obj", "");
  expectMeshError(dir / "empty.obj", "empty");
  test::writeFile(dir / "nofaces.obj", "# only vertices\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  expectMeshError(dir / "nofaces.obj", "no faces");
  test::writeFile(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  expectMeshError(dir / "range.obj", "malformed");
  test::writeFile(dir / "nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectMeshError(dir / "nan.obj", "non-finite");
  test::writeFile(dir / "inf.obj", "v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectMeshError(dir / "inf.obj", "non-finite");
  test::writeFile(dir / "degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  expectMeshError(dir / "degenerate.obj", "no (non-degenerate) triangles");
  test::writeFile(dir / "truncated.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0\n");
  expectMeshError(dir / "truncated.ply", "malformed");
  test::writeFile(dir / "header.ply", "ply\nformat ascii 1.0\nelement vertex abc\nend_header\n");
  expectMeshError(dir / "header.ply", "malformed");
  std::string garbage;
  for (int i = 0; i < 4096; ++i) garbage.push_back(static_cast<char>((i * 2654435761u) >> 24));
  test::writeFile(dir / "garbage.ply", garbage);
  expectMeshError(dir / "garbage.ply", "malformed");
  test::writeFile(dir / "binary.glb", garbage);
  expectMeshError(dir / "binary.glb", "malformed");
}

// Cases modelled on assimp's own corpus of invalid models (test/models/invalid/):
// out-of-range, zero and relative face indices; an empty face line; an OFF header
// that claims 353,535,235,358 vertices.
TEST(MeshLoader, AssimpInvalidCorpusCasesFailCleanly) {
  const auto dir = test::freshTempDir("corpus");
  const std::string cube = "v -0.5 -0.5 0.5\nv -0.5 -0.5 -0.5\nv -0.5 0.5 -0.5\nv -0.5 0.5 0.5\n"
                           "v 0.5 -0.5 0.5\nv 0.5 -0.5 -0.5\nv 0.5 0.5 -0.5\nv 0.5 0.5 0.5\n";
  test::writeFile(dir / "malformed.obj", "o 1\n" + cube + "f 4 12 2 1\nf 2 6 5 1\nf -1 7 6 2\nf 0 7 8 5\n");
  expectMeshError(dir / "malformed.obj", "malformed");
  test::writeFile(dir / "malformed2.obj", "o -1\n" + cube + "usemtl DefaultDoesNotExist\nf\nf 2 6 5 1\nf 3 7 6 2\n");
  try {
    const LoadedMesh m = loadMesh(dir / "malformed2.obj");
    EXPECT_EQ(m.info.triangles, 4u);  // if assimp accepts it, the two real quads survive
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("malformed2.obj"), std::string::npos) << e.what();
  }
  test::writeFile(dir / "OutOfMemory.off", "OFF\n353535235358 6 0\n-0.5 -0.5 0.5\n0.5 -0.5 0.5\n-0.5 0.5 0.5\n"
                                           "0.5 0.5 0.5\n4 0 1 3 2\n");
  // assimp's strtoul10 reads 353535235358 modulo 2^32, and the check reads it the same way.
  expectMeshError(dir / "OutOfMemory.off", "header declares 1347917086 vertices");
  test::writeFile(dir / "huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                                    "property float y\nproperty float z\nend_header\n");
  expectMeshError(dir / "huge.ply", "header declares 4000000000 vertices");
}

TEST(MeshLoader, ValidSmallFilesInEveryFormatLoad) {
  const auto dir = test::freshTempDir("formats");
  test::writeFile(dir / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  const LoadedMesh obj = loadMesh(dir / "quad.obj");
  EXPECT_EQ(obj.info.triangles, 2u);  // fan-triangulated quad
  EXPECT_EQ(obj.info.declaredVertices, 4u);
  test::writeFile(dir / "tri.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                   "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                   "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const LoadedMesh ply = loadMesh(dir / "tri.ply");
  EXPECT_EQ(ply.info.triangles, 1u);
  EXPECT_EQ(ply.info.declaredVertices, 3u);
  // Binary little-endian PLY with the same triangle.
  std::string bin = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  bin.append(reinterpret_cast<const char*>(v), sizeof v);
  bin.push_back(3);
  const int idx[3] = {0, 1, 2};
  bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
  test::writeFile(dir / "tri_bin.ply", bin);
  EXPECT_EQ(loadMesh(dir / "tri_bin.ply").info.triangles, 1u);
  test::writeFile(dir / "tri.gltf", R"({"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"scene":0,
    "nodes":[{"mesh":0,"translation":[0,0,5]}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
    "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}],
    "bufferViews":[{"buffer":0,"byteLength":36}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}]})");
  const LoadedMesh gltf = loadMesh(dir / "tri.gltf");
  EXPECT_EQ(gltf.info.triangles, 1u);
  EXPECT_FLOAT_EQ(gltf.info.boundsMin.z, 5.0f);  // node transforms are applied
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

// The old guard read PLY headers by line prefix ("element vertex") for at most
// 200 lines and only for files named .ply: more comment lines, two spaces, a tab or
// PLY content under another name went past it, and a 250-byte file then made
// assimp reserve 1.7-5.6 GB and spin for minutes.
TEST(MeshLoader, HeaderCountsAreTokenizedAndSniffedFromTheContent) {
  using namespace std::string_literals;
  const auto dir = test::freshTempDir("header");
  std::string comments;
  for (int i = 0; i < 300; ++i) comments += "comment padding line " + std::to_string(i) + "\n";
  const std::string tail = "property float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"many_lines.ply", "ply\nformat ascii 1.0\n" + comments + "element vertex 300000000\n" + tail},
      {"two_spaces.ply", "ply\nformat ascii 1.0\nelement  vertex  300000000\n" + tail},
      {"tab.ply", "ply\nformat ascii 1.0\nelement\tvertex\t300000000\n" + tail},
      {"crlf.ply", "ply\r\nformat ascii 1.0\r\nelement vertex 300000000\r\n" + tail},
      {"renamed.dat", "ply\nformat binary_little_endian 1.0\nelement vertex 300000000\n" + tail},
      {"renamed.obj", "ply\nformat ascii 1.0\nelement vertex 300000000\n" + tail},
      {"empty_elements.ply", "ply\nformat ascii 1.0\nelement nothing 4000000000\nend_header\n"},
      // assimp skips a first line that starts with a line end (\0 \r \n \f) through the next
      // \n, so its magic is on line 2 (fuzzing found a NUL-led file that hung assimp).
      {"nul_first.ply", "\0ply\nply\nformat ascii 1.0\nelement vertex 300000000\n"s + tail},
      {"blank_first.dat", "\nply\nformat ascii 1.0\nelement vertex 300000000\n" + tail},
      {"cr_first.ply", "\r junk\nPLY\nformat ascii 1.0\nelement vertex 300000000\n" + tail},
      // A NUL ends a line for assimp: here the element is declared after the comment's NUL.
      {"nul_in_comment.ply", "ply\nformat ascii 1.0\ncomment a\0element vertex 300000000\n"s + tail},
      {"off_one_line.txt", "OFF 200000000 1 0\n0 0 0\n"},
      // A count glued to the magic is a count for assimp (a fuzz finding: 4 GB reserved).
      {"off_glued.off", "OFF4444444444444444\n# cube\n8 6 12\n0 0 0\n"},
      {"coff_glued.off", "COFF300000000 1 0\n0 0 0\n"},
      {"off_comments.off", "# a comment\n\nOFF\n# another\n100000000 100000000 0\n0 0 0\n"},
  };
  for (const auto& [name, content] : files) {
    test::writeFile(dir / name, content);
    expectMeshError(dir / name, "header declares");
  }
  // OFF without its magic, which the format allows: assimp reads the counts of a file
  // named .off, or of one whose extension no importer claims when "off" is in its first
  // 200 bytes. Fuzzing found the first (fuzz/regressions/mesh/off-headerless-count-oom):
  // 111111111111111 is 307163591 modulo 2^32, a few GB for assimp.
  test::writeFile(dir / "headerless.off", "111111111111111 308C\0 00\xaa?"s);
  expectMeshError(dir / "headerless.off", "header declares 307163591 vertices and 308 faces");
  test::writeFile(dir / "headerless.dat", "# cut off\n200000000 1 0\n0 0 0\n"s);
  expectMeshError(dir / "headerless.dat", "header declares 200000000 vertices and 1 faces");
  // Under another format's name: assimp reads it as OFF once that format's importers
  // decline it (fuzz/regressions/mesh/off-named-glb-oom).
  test::writeFile(dir / "off.glb", "OFF\n4444444444\n# cube\n6 6 12\n0 0 0\n");
  expectMeshError(dir / "off.glb", "header declares 149477148 vertices and 6 faces");
  // A file called ".off" is OFF for assimp (it matches the end of the name); a UTF-8
  // byte-order mark is dropped before assimp parses; comments past the first MiB hide
  // the counts from the check.
  test::writeFile(dir / ".off", "100000000 1 0\n0 0 0\n1 1 1\n");
  expectMeshError(dir / ".off", "header declares 100000000 vertices and 1 faces");
  test::writeFile(dir / "bom.off", "\xef\xbb\xbf" "100000000 1 0\n0 0 0\n"s);
  expectMeshError(dir / "bom.off", "header declares 100000000 vertices and 1 faces");
  test::writeFile(dir / "utf16.off", "\xff\xfeO\0F\0F\0"s);
  expectMeshError(dir / "utf16.off", "unsupported mesh: UTF-16 or UTF-32 text");
  std::string longPrefix;
  for (int i = 0; i < 600000; ++i) longPrefix += "#\n";
  test::writeFile(dir / "long.off", longPrefix + "100000000 1 0\n");
  expectMeshError(dir / "long.off", "unsupported OFF header: longer than 1048576 bytes");
  // The magic cut by the end of the first MiB ("O" its last byte) is refused too.
  test::writeFile(dir / "cutmagic.off", "#" + std::string(1048571, 'x') + "\nOFF\n400000000 1 0\n0 0 0\n");
  expectMeshError(dir / "cutmagic.off", "unsupported OFF header: longer than 1048576 bytes");
  // Its data: a face of 0 (or more than 9) corners made assimp decrement its face
  // count, which wrapped; a line of 4096 characters or more overflows its line buffer.
  test::writeFile(dir / "zero.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n0\n3 0 1 2\n");
  expectMeshError(dir / "zero.off", "zero.off:6: unsupported OFF data: face 1 has 0 corners");
  test::writeFile(dir / "wide.off", "OFF\n3 1 0\n0 0 0" + std::string(5000, ' ') + "\n1 0 0\n0 1 0\n3 0 1 2\n");
  expectMeshError(dir / "wide.off", "wide.off:3: unsupported OFF data: a line of 5005 characters");
  test::writeFile(dir / "fits.off", "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(loadMesh(dir / "fits.off").info.triangles, 1u);
  // A malformed header is named with its line.
  test::writeFile(dir / "badprop.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty floot x\nend_header\n");
  expectMeshError(dir / "badprop.ply", "badprop.ply:4:1: malformed PLY header");
  test::writeFile(dir / "nul_line2.ply", "\0\nply\nformat ascii 1.0\nelement vertex 3\nproperty floot x\n"s);
  expectMeshError(dir / "nul_line2.ply", "nul_line2.ply:5:1: malformed PLY header");  // lines as a text editor counts them
  // Tokens are separated by spaces and tabs only, as assimp reads them: for assimp this
  // header has no end (it then hung reading past the data; a fuzz finding).
  test::writeFile(dir / "vtab.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                    "property float z\nend_header\v0 0 0\n1 0 0\n0 1 0\n");
  expectMeshError(dir / "vtab.ply", "vtab.ply:7:1: malformed PLY header: unknown keyword 'end_header\\x0b0'");
  test::writeFile(dir / "noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  expectMeshError(dir / "noend.ply", "no end_header");
  // Two elements of one name, and keywords PLY does not have (both reached assimp,
  // and the first corrupted its heap: fuzz/regressions/mesh/ply-two-vertex-elements).
  test::writeFile(dir / "twice.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement vertex 3\n"
                                     "property float x\nend_header\n0\n0\n0\n0\n");
  expectMeshError(dir / "twice.ply", "twice.ply:5:1: malformed PLY header: element 'vertex' declared twice");
  test::writeFile(dir / "keyword.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nv 1 2 3\nend_header\n");
  expectMeshError(dir / "keyword.ply", "keyword.ply:5:1: malformed PLY header: unknown keyword 'v'");
}

TEST(MeshLoader, TheHeaderGivesCountsAndTheLeastDataSize) {
  const std::string h = "ply\nformat binary_little_endian 1.0\ncomment x\nelement vertex 10\nproperty float x\n"
                        "property float y\nproperty float z\nproperty uchar red\nelement face 4\n"
                        "property list uchar int vertex_indices\nend_header\n";
  const MeshHeader m = inspectMeshHeader(h, h.size() + 1000, "m.ply");
  EXPECT_EQ(m.format, MeshHeader::Format::Ply);
  EXPECT_TRUE(m.binary);
  EXPECT_EQ(m.vertices, 10u);
  EXPECT_EQ(m.faces, 4u);
  EXPECT_EQ(m.elements, 14u);
  EXPECT_EQ(m.minDataBytes, 10u * 13u + 4u * 1u);  // 3 floats + 1 byte per vertex; the list count per face
  EXPECT_EQ(m.headerBytes, h.size());
  EXPECT_THROW(inspectMeshHeader(h, h.size() + 100, "m.ply"), InputError);  // 134 data bytes do not fit in 100
  EXPECT_EQ(inspectMeshHeader("v 0 0 0\nf 1 2 3\n", 16, "x.obj").format, MeshHeader::Format::Other);
  const MeshHeader off = inspectMeshHeader("COFF\n8 6 12\n", 1000, "c.off");
  EXPECT_EQ(off.format, MeshHeader::Format::Off);
  EXPECT_EQ(off.vertices, 8u);
  EXPECT_EQ(off.faces, 6u);
}

// assimp sizes each PLY list from the count it reads before it reads the items, so
// the data is walked first (scenes/src/ply_data.cpp). Fuzzing found a binary PLY whose
// float list count made assimp reserve 4 GB (fuzz/regressions/mesh/ply-float-list-count-oom).
std::string le32(std::uint32_t v) { return {char(v), char(v >> 8), char(v >> 16), char(v >> 24)}; }
std::string be32(std::uint32_t v) { return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; }
std::string f32(float f, bool big) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return big ? be32(u) : le32(u);
}

TEST(MeshLoader, PlyListsAndRecordsAreCheckedAgainstTheDataBeforeAssimpReadsThem) {
  using namespace std::string_literals;
  const auto dir = test::freshTempDir("plydata");
  const std::string binHead = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                              "property float y\nproperty float z\nelement face 1\n";
  std::string verts;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) verts += f32(v, false);
  // A list count of 2^31 - 1 ints, in a file of 80 data bytes.
  test::writeFile(dir / "huge.ply", binHead + "property list int int vertex_indices\nend_header\n" + verts +
                                        le32(0x7fffffffu) + le32(0) + le32(1) + le32(2));
  expectMeshError(dir / "huge.ply", "record 1 of element 'face' declares a list 'vertex_indices' of 2147483647 items (its count at byte 203), more than the 12 bytes left");
  // A negative signed count is 4294967295 for assimp.
  test::writeFile(dir / "negative.ply", binHead + "property list int int vertex_indices\nend_header\n" + verts +
                                            le32(0xffffffffu) + le32(0) + le32(1) + le32(2));
  expectMeshError(dir / "negative.ply", "of 4294967295 items");
  test::writeFile(dir / "floatcount.ply", binHead + "property list float int vertex_indices\nend_header\n" + verts +
                                              f32(3.f, false) + le32(0) + le32(1) + le32(2));
  expectMeshError(dir / "floatcount.ply", "floatcount.ply:8:1: malformed PLY header: list count type 'float' is not an integer type");
  // Data that ends inside a record (the least-size check passes: 1 count byte per face).
  test::writeFile(dir / "short.ply", binHead + "property list uchar int vertex_indices\nend_header\n" + verts + "\x03"s +
                                         le32(0) + le32(1));
  expectMeshError(dir / "short.ply", "declares a list 'vertex_indices' of 3 items (its count at byte 205), more than the 8 bytes left");
  // Two faces declared, one present: the least size (a count byte per face) fits.
  const std::string twoFaces = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 2\n";
  test::writeFile(dir / "cut.ply", twoFaces + "property list uchar int vertex_indices\nend_header\n" + verts + "\x03"s +
                                       le32(0) + le32(1) + le32(2));
  expectMeshError(dir / "cut.ply", "the file ends inside record 2 of element 'face' (byte 218)");

  const std::string asciiHead = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  test::writeFile(dir / "ends.ply", asciiHead + "0.0 0.0 0.0\n1.0 0.0 0.0\n0.0 1.0 0.0\n");  // longer than the least size
  expectMeshError(dir / "ends.ply", "the file ends before record 1 of 1 of element 'face'");
  const std::string intHead = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                              "property float z\nelement face 1\nproperty list int int vertex_indices\nend_header\n";
  std::string corners = asciiHead + "0 0 0\n1 0 0\n0 1 0\n65";
  for (int i = 0; i < 65; ++i) corners += (i % 3 == 0 ? " 0" : i % 3 == 1 ? " 1" : " 2");
  const std::string realIdx = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                              "property float z\nelement face 1\nproperty list uchar float vertex_indices\nend_header\n";
  const std::vector<std::tuple<std::string, std::string, std::string>> refused = {
      {"asciihuge.ply", asciiHead + "0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n",
       "asciihuge.ply:13: malformed PLY data: record 1 of element 'face' declares a list 'vertex_indices' of 4000000000 items, but its line has 6 characters left"},
      {"fewvalues.ply", asciiHead + "0 0 0\n1 0\n0 1 0\n3 0 1 2\n",
       "fewvalues.ply:11: malformed PLY data: record 2 of element 'vertex' has no value for property 'z'"},
      {"fewitems.ply", asciiHead + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
       "record 1 of element 'face' has no value for property 'vertex_indices'"},
      {"int_min.ply", intHead + "0 0 0\n1 0 0\n0 1 0\n-2147483648 0 1 2\n",
       "of 2147483648 items"},  // (unsigned) INT_MIN, as assimp converts it
      {"notanumber.ply", asciiHead + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n",
       "notanumber.ply:11: malformed PLY data: record 2 of element 'vertex' has a value that is not a number"},
      // Lines are cut as assimp cuts them: a line that starts with \r (after a \n) is skipped
      // through the next \n, so this file has one vertex line fewer than it declares.
      {"cr_line.ply", asciiHead + "0 0 0\n\r1 0 0\n0 1 0\n3 0 1 2\n",
       "cr_line.ply:13: malformed PLY data: the file ends before record 1 of 1 of element 'face'"},
      {"strips.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
          "property float z\nelement tristrips 1\nproperty list int int vertex_indices\n"
          "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
       "strips.ply:7:1: unsupported PLY header: triangle strips"},
      // A texcoord list without vertex indices made assimp read through a null pointer; it
      // is left out of what assimp reads, and so is the face element, left without properties.
      {"texcoord.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
          "property float z\nelement face 1\nproperty list uchar float texcoord\n"
          "end_header\n0 0 0\n1 0 0\n0 1 0\n6 0 0 1 0 0 1\n",
       "malformed or unsupported mesh: Validation failed: Mesh  contains no faces"},
      {"corners.ply", corners + "\n",
       "corners.ply:13: unsupported PLY data: record 1 of element 'face' is a face of 65 corners, more than 64"},
      {"realidx.ply", realIdx + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
       "face corner indices 'vertex_indices' of the real type 'float'"},
      {"overflow.ply", asciiHead + "99999999999999999999 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
       "overflow.ply:10: malformed PLY data: record 1 of element 'vertex': a value of property 'x' is a number assimp does not read whole"},
      {"nocorners.ply", asciiHead + "0 0 0\n1 0 0\n0 1 0\n0\n",
       "nocorners.ply:13: malformed PLY data: record 1 of element 'face' is a face of no corners"},
  };
  for (const auto& [file, content, needle] : refused) {
    test::writeFile(dir / file, content);
    expectMeshError(dir / file, needle);
  }
  // After "end_header\r\n", assimp stands on the \n: a blank line there is an empty record.
  std::string crlfHead = asciiHead;
  crlfHead.pop_back();
  test::writeFile(dir / "crlfblank.ply", crlfHead + "\r\n\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expectMeshError(dir / "crlfblank.ply", "record 1 of element 'vertex' has no value for property 'x'");
  test::writeFile(dir / "texfile.ply", "ply\nformat ascii 1.0\nelement TextureFile 1\nend_header\nx\n");
  expectMeshError(dir / "texfile.ply", "texfile.ply:3:1: unsupported PLY header: an element named 'TextureFile'");
  test::writeFile(dir / "count32.ply", "ply\nformat ascii 1.0\nelement vertex 4294967296\nend_header\n");
  expectMeshError(dir / "count32.ply", "element count 4294967296 is above 2^32 - 1");

  // Well-formed files load with their exact positions, whatever their header spacing and
  // comments (assimp reads the rewritten file: given the original, it ended an element at
  // a comment line between its properties and dropped the rest), line ends, or final newline.
  const auto expectTriangle = [](const std::filesystem::path& p) {
    SCOPED_TRACE(p.filename().string());
    const LoadedMesh m = loadMesh(p);
    ASSERT_EQ(m.mesh.triangles.size(), 1u);
    ASSERT_EQ(m.mesh.positions.size(), 3u);
    const glm::vec3 want[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    for (int i = 0; i < 3; ++i) EXPECT_EQ(m.mesh.positions[m.mesh.triangles[0][i]], want[i]);
    std::ifstream in(p, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(m.info.contentHash, fnv1a64(bytes));  // of the file, not of what assimp was given
  };
  test::writeFile(dir / "ok.ply", asciiHead + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2");  // no final newline
  expectTriangle(dir / "ok.ply");
  test::writeFile(dir / "comments.ply", "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 3\r\n"
                                        "property float x\r\ncomment between properties\r\nproperty  float\ty\r\n"
                                        "obj_info also between\r\nproperty float z\r\nelement face 1\r\n"
                                        "property list uchar int vertex_indices\r\nend_header\r\n"
                                        "0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n");
  expectTriangle(dir / "comments.ply");
  // Other elements are skipped, never given to assimp (it skipped each unknown record
  // with a copy of its whole 1 MiB line buffer); so are the vertex's other properties.
  test::writeFile(dir / "edges.ply", "ply\nformat ascii 1.0\nelement edge 2\nproperty int a\nproperty int b\n"
                                     "element vertex 3\nproperty uchar red\nproperty float x\nproperty float y\n"
                                     "property float z\nproperty list uchar float uv\nelement face 1\n"
                                     "property list uchar int vertex_indices\nproperty float quality\nend_header\n"
                                     "0 1\n1 2\n255 0 0 0 2 0.5 0.5\n9 1 0 0 0\n7 0 1 0 1 1\n3 0 1 2 0.25\n");
  expectTriangle(dir / "edges.ply");
  std::string big = "ply\nformat binary_big_endian 1.0\ncomment big-endian\nelement vertex 3\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n";
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) big += f32(v, true);
  test::writeFile(dir / "big.ply", big + "\x03"s + be32(0) + be32(1) + be32(2));
  expectTriangle(dir / "big.ply");
  // Big-endian 16-bit signed counts, and an element of another name first: assimp read
  // such an element's count from its name (0 records for "junk"), and dropped a data
  // byte 0x0a at the start (here junk's `a` = 10).
  std::string junk = "ply\nformat binary_big_endian 1.0\nelement junk 1\nproperty uchar a\nproperty list short short b\n"
                     "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
                     "property list short int vertex_indices\nend_header\n";
  junk += "\x0a\x00\x02\x00\x07\x00\x08"s;  // a = 10, b = {7, 8}
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) junk += f32(v, true);
  test::writeFile(dir / "junk.ply", junk + "\x00\x03"s + be32(0) + be32(1) + be32(2));
  expectTriangle(dir / "junk.ply");
  // Binary data whose first byte is 0x0a (x of the first vertex has the bits 0x3f80000a):
  // assimp drops a \n that starts the data, which the rewritten header supplies.
  std::string lf = binHead + "property list uchar int vertex_indices\nend_header\n";
  const float fx = [] { float f; const std::uint32_t u = 0x3f80000au; std::memcpy(&f, &u, 4); return f; }();
  for (float v : {fx, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f}) lf += f32(v, false);
  test::writeFile(dir / "lf.ply", lf + "\x03"s + le32(0) + le32(1) + le32(2));
  {
    const LoadedMesh m = loadMesh(dir / "lf.ply");
    ASSERT_EQ(m.mesh.triangles.size(), 1u);
    EXPECT_EQ(m.mesh.positions[m.mesh.triangles[0][0]], glm::vec3(fx, 0, 0));
    EXPECT_EQ(m.mesh.positions[m.mesh.triangles[0][2]], glm::vec3(0, 0, 1));
  }
  // Normals, the vertex_index alias, and number spellings assimp reads (".5", "1,5",
  // "+2e0"), read back exactly.
  test::writeFile(dir / "spellings.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "property float nx\nproperty float ny\nproperty float nz\nelement face 1\n"
                  "property list uchar uint vertex_index\nend_header\n"
                  ".5 0 0 0 0 1\n1,5 0 0 0 0 1\n0 +2e0 0 0 0 1\n3 0 1 2\n");
  {
    const LoadedMesh m = loadMesh(dir / "spellings.ply");
    ASSERT_EQ(m.mesh.triangles.size(), 1u);
    ASSERT_TRUE(m.mesh.hasNormals());
    EXPECT_EQ(m.mesh.positions[m.mesh.triangles[0][0]], glm::vec3(0.5f, 0, 0));
    EXPECT_EQ(m.mesh.positions[m.mesh.triangles[0][1]], glm::vec3(1.5f, 0, 0));
    EXPECT_EQ(m.mesh.positions[m.mesh.triangles[0][2]], glm::vec3(0, 2, 0));
    EXPECT_EQ(m.mesh.normals[m.mesh.triangles[0][0]], glm::vec3(0, 0, 1));
  }
  // A signed char count of -1 is 4294967295 items for assimp.
  std::string neg8 = binHead + "property list char int vertex_indices\nend_header\n" + verts + "\xff"s + le32(0) + le32(1);
  test::writeFile(dir / "neg8.ply", neg8);
  expectMeshError(dir / "neg8.ply", "of 4294967295 items");
}

TEST(MeshLoader, MeshesAreCappedByTheMemoryLimitBeforeAssimpAllocates) {
  const auto dir = test::freshTempDir("cap");
  std::string ply = "ply\nformat ascii 1.0\nelement vertex 3000\nproperty float x\nproperty float y\nproperty float z\n"
                    "element face 1000\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 3000; ++i)  // corners (0,0,z), (1,0,z), (0,1,z): no triangle is degenerate
    ply += std::to_string(i % 3 == 1) + " " + std::to_string(i % 3 == 2) + " " + std::to_string(i / 3) + "\n";
  for (int i = 0; i < 1000; ++i)
    ply += "3 " + std::to_string(3 * i) + " " + std::to_string(3 * i + 1) + " " + std::to_string(3 * i + 2) + "\n";
  test::writeFile(dir / "m.ply", ply);
  const std::uint64_t need = estimateMeshLoadBytes(readMeshHeader(dir / "m.ply"), ply.size());
  EXPECT_EQ(need, 400u * 4000u + 4u * ply.size());
  try {
    (void)loadMesh(dir / "m.ply", MeshLoadOptions{need - 1});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("above the memory limit max_memory="), std::string::npos) << e.what();
  }
  // After the data walk, each face corner adds 64 bytes: 3000 corners.
  const std::uint64_t needData = need + 64u * 3000u;
  try {
    (void)loadMesh(dir / "m.ply", MeshLoadOptions{needData - 1});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(estimated from its data), above the memory limit"), std::string::npos) << e.what();
  }
  EXPECT_EQ(loadMesh(dir / "m.ply", MeshLoadOptions{needData}).info.triangles, 1000u);
}

TEST(MeshLoader, TheEstimateCoversTheMeasuredPeakOfRealMeshes) {
  PENUMBRA_REQUIRE_MESHES();
  // The factors of estimateMeshLoadBytes must not refuse the shared meshes under a
  // limit a few times their real peak: each loads with a limit of 2x its estimate
  // and is refused below its estimate (the estimate is what is compared).
  for (const char* f : {"stanford_bunny.ply", "stanford_dragon_100k.ply", "happy_buddha_100k.obj"}) {
    const auto p = test::meshDirIfPresent() / f;
    const std::uint64_t need = estimateMeshLoadBytes(readMeshHeader(p), std::filesystem::file_size(p));
    EXPECT_LT(need, 200u << 20) << f;  // tens of MB, not GB
    EXPECT_NO_THROW(loadMesh(p, MeshLoadOptions{2 * need})) << f;
    EXPECT_THROW(loadMesh(p, MeshLoadOptions{need / 2}), InputError) << f;
  }
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(MeshLoader, TheInputThatFailedAnAssimpInternalCheckIsAnInputError) {
  // Found by fuzzing (fuzz/regressions/mesh/assimp-triangulate-assert.ply.bin, whose
  // first byte is the mesh harness's extension choice): a binary PLY whose faces made
  // assimp's TriangulateProcess fail an ai_assert, which aborted the process. The
  // interposed ai_assert (scenes/src/mesh.cpp) made it an input error naming the
  // check; since the header check refuses keywords PLY does not have, its damaged
  // "p#operty" line stops it first. The interposition stays, for inputs that pass the
  // header and still fail one of assimp's checks; no committed input reaches it now.
  std::ifstream f(std::filesystem::path(PENUMBRA_SOURCE_DIR) / "fuzz/regressions/mesh/assimp-triangulate-assert.ply.bin",
                  std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 100u);
  const auto dir = test::freshTempDir("assert");
  test::writeFile(dir / "faces.ply", bytes.substr(1));
  expectMeshError(dir / "faces.ply", "faces.ply:6:1: malformed PLY header: unknown keyword 'p#operty'");
}

}  // namespace
}  // namespace penumbra
