#include "penumbra/scenes/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cctype>
#include <optional>
#include <stdexcept>
#include <set>
#include <string>
#include <string_view>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>

#include <assimp/Importer.hpp>
#include <assimp/ParsingUtils.h>
#include <assimp/fast_atof.h>

#include "penumbra/core/error.h"
#include "penumbra/core/hash.h"
#include "penumbra/core/memory.h"
#include "ply_data.h"

// Debian's assimp is built with ASSIMP_BUILD_DEBUG: its ai_assert checks abort the
// process on inputs its importers do not expect (fuzzing found a 345-byte binary PLY
// whose faces make TriangulateProcess.cpp:238 fail: `penumbra render` died with
// SIGABRT). Every ai_assert in libassimp calls Assimp::aiAssertViolation through the
// PLT, so this definition interposes the library's: the violation becomes an
// exception, which Importer::ReadFile catches (it returns no scene and keeps the
// message as its error string), and loadMesh reports a malformed mesh. The test
// MeshLoader.AssimpInternalChecksBecomeInputErrors fails if the interposition ever
// stops working.
namespace Assimp {
void aiAssertViolation(const char* failedExpression, const char* file, int line) {
  std::string where = file ? file : "?";
  if (const auto slash = where.find_last_of('/'); slash != std::string::npos) where = where.substr(slash + 1);
  throw std::runtime_error(std::string("assimp's internal check failed: ") + (failedExpression ? failedExpression : "?") +
                           " (" + where + ":" + std::to_string(line) + ")");
}
}  // namespace Assimp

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

namespace {

constexpr std::size_t kMaxHeaderBytes = 1 << 20;  // PLY headers are a few hundred bytes

/// Tokens of one line, separated by runs of the characters `isSeparator` accepts
/// (by default any whitespace).
template <typename IsSeparator>
std::vector<std::string> tokens(std::string_view line, IsSeparator isSeparator) {
  std::vector<std::string> t;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isSeparator(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !isSeparator(line[i])) ++i;
    if (i > b) t.emplace_back(line.substr(b, i - b));
  }
  return t;
}

/// A token as a message shows it: control and non-ASCII bytes as \xNN, so that the
/// message stays one readable line.
std::string printable(const std::string& token) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (const char c : token) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    }
  }
  return out;
}


/// A count: digits only; values above 2^62 are as absurd as 2^62 and are capped.
std::optional<std::uint64_t> parseCount(const std::string& s) {
  if (s.empty() || s.size() > 30) return std::nullopt;
  std::uint64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = std::min<std::uint64_t>(v * 10 + static_cast<std::uint64_t>(c - '0'), std::uint64_t(1) << 62);
  }
  return v;
}


/// Whether assimp may read this file with its OFF importer: when it is named .off (any
/// case), and when "off" (any case, NULs removed) is in its first 200 bytes, as
/// BaseImporter::SearchFileHeaderForToken looks for it: assimp falls back to signature
/// detection over all its importers whenever the importers of the file's extension
/// decline it (fuzzing found OFF content named .glb, which the glTF importers declined
/// and the OFF importer then read, with a vertex count of 4444...4).
bool offCandidate(std::string_view head, const std::string& name) {
  // The end of the name, as Importer::ReadFile matches extensions (a file called
  // ".off" has no extension for std::filesystem, but is OFF for assimp).
  std::string lower = name;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower.size() >= 4 && lower.compare(lower.size() - 4, 4, ".off") == 0) return true;
  std::string first;
  for (const char c : head.substr(0, 200))
    if (c) first += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return first.find("off") != std::string::npos;
}

std::string readHead(const std::filesystem::path& path, std::size_t n) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec) n = static_cast<std::size_t>(std::min<std::uintmax_t>(n, size));
  std::ifstream in(path, std::ios::binary);
  std::string head(n, '\0');
  in.read(head.data(), static_cast<std::streamsize>(n));
  head.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  return head;
}

std::uint64_t saturate(long double v) { return static_cast<std::uint64_t>(std::min<long double>(v, 1.8e19L)); }

}  // namespace

namespace {

/// The lines assimp's OFFImporter reads after the counts, walked with its own
/// GetNextLine rules (a line ends at \r \n \0 \f, and every line end after it is
/// skipped). assimp copies each line into a 4096-byte buffer and writes its NUL one
/// byte past the end when the line fills it; and a face line of 0 or more than 9
/// corners makes it decrement its face count, which then wraps below 0 and sends its
/// validation past the faces' array. Both are refused here.
void checkOffData(std::string_view bytes, const MeshHeader& h, const std::string& name) {
  std::size_t pos = std::min<std::size_t>(h.headerBytes, bytes.size());
  const auto isEnd = [](char c) { return c == '\r' || c == '\n' || c == '\0' || c == '\f'; };
  std::string line;
  std::uint64_t lineNo = 1 + static_cast<std::uint64_t>(std::count(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
  std::size_t counted = pos;
  const auto nextLine = [&] {
    if (pos >= bytes.size() || bytes[pos] == '\0') return false;
    lineNo += static_cast<std::uint64_t>(std::count(bytes.begin() + static_cast<std::ptrdiff_t>(counted),
                                                    bytes.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
    counted = pos;
    const std::size_t begin = pos;
    while (pos < bytes.size() && !isEnd(bytes[pos])) ++pos;
    if (pos - begin >= 4096)
      fileError(name, std::to_string(lineNo), "unsupported OFF data: a line of ", pos - begin,
                " characters (assimp reads at most 4095)");
    line.assign(bytes.substr(begin, pos - begin));
    while (pos < bytes.size() && isEnd(bytes[pos]) && bytes[pos] != '\0') ++pos;
    return true;
  };
  for (std::uint64_t i = 0; i < h.vertices; ++i)
    if (!nextLine()) return;
  for (std::uint64_t i = 0; i < h.faces; ++i) {
    if (!nextLine()) return;
    const char* sz = line.c_str();
    Assimp::SkipSpaces(&sz);
    const unsigned corners = Assimp::strtoul10(sz, &sz);
    if (corners == 0 || corners > 9)
      fileError(name, std::to_string(lineNo), "unsupported OFF data: face ", i + 1, " has ", corners,
                " corners (assimp reads faces of 1 to 9)");
  }
}

}  // namespace

MeshHeader inspectMeshHeader(std::string_view head, std::uint64_t fileSize, const std::string& name) {
  MeshHeader h;
  // PLY: the content starts with the magic "ply", whatever the file is called. Any
  // case, and whatever follows: assimp's PLY reader accepts "Ply"/"PLY" too, so a
  // stricter test would let such files reach it unchecked (fuzzing found a 422-byte
  // "Ply" file with a garbled binary header that crashed assimp with SIGSEGV).
  //
  // Lines are cut as assimp's IOStreamBuffer::getNextLine cuts them, so that the
  // header read here is the one assimp would read: a line ends at any of \r \n \0 \f,
  // and a line that starts at one of those first skips through the next \n. A file
  // whose first byte is a NUL (or an empty first line) therefore has its magic on the
  // next line for assimp; fuzzing found "\0ply\nply\nformat binary..." that skipped
  // this check and hung assimp's reader. (assimp itself is now given a rewritten file,
  // ply_data.h, so the two readings cannot drift apart.)
  const auto lower = [](char c) { return static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c); };
  const auto isLineEnd = [](char c) { return c == '\r' || c == '\n' || c == '\0' || c == '\f'; };
  // One assimp line from `pos` (just past the previous line's end character):
  // [begin, end); `pos` moves past its end character. False when the head has no
  // complete line left.
  const auto nextLine = [&](std::size_t& pos, std::size_t& begin, std::size_t& end) {
    if (pos < head.size() && isLineEnd(head[pos])) {
      const std::size_t nl = head.find('\n', pos);
      if (nl == std::string_view::npos) return false;
      pos = nl + 1;
    }
    begin = pos;
    while (pos < head.size() && !isLineEnd(head[pos])) ++pos;
    end = pos;
    if (pos >= head.size()) return false;
    ++pos;
    return true;
  };
  std::size_t magicPos = 0, magicBegin = 0, magicEnd = 0;
  (void)nextLine(magicPos, magicBegin, magicEnd);  // an unterminated first line still counts
  const bool ply = magicEnd - magicBegin >= 3 && lower(head[magicBegin]) == 'p' &&
                   lower(head[magicBegin + 1]) == 'l' && lower(head[magicBegin + 2]) == 'y';
  if (ply) {
    h.format = MeshHeader::Format::Ply;
    std::size_t pos = magicPos;
    bool ended = false, sawFormat = false;
    std::set<std::string> elementNames;
    std::uint64_t minBytes = 0;  // per element of the element being declared
    std::string element;
    std::uint64_t count = 0;
    auto closeElement = [&] {
      if (element.empty()) return;
      // Every element takes at least one byte in the file, even one without
      // properties: a huge count of empty elements would make the reader spin.
      h.minDataBytes = saturate(static_cast<long double>(h.minDataBytes) +
                                static_cast<long double>(count) * static_cast<long double>(std::max<std::uint64_t>(minBytes, 1)));
      h.elements = saturate(static_cast<long double>(h.elements) + static_cast<long double>(count));
      if (element == "vertex") h.vertices = count;
      if (element == "face") h.faces = count;
      element.clear();
    };
    for (;;) {
      std::size_t begin = 0, end = 0;
      if (!nextLine(pos, begin, end)) break;
      // Separated by spaces and tabs only, as assimp's PLY parser (IsSpace) reads them:
      // "end_header\v0 0 0" is not the end of the header for assimp, which then read
      // past its data looking for one and hung (fuzz finding).
      const std::vector<std::string> t =
          tokens(head.substr(begin, end - begin), [](char c) { return c == ' ' || c == '\t'; });
      const auto line = 1 + std::count(head.begin(), head.begin() + static_cast<std::ptrdiff_t>(begin), '\n');
      const std::string where = std::to_string(line) + ":1";
      if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
      if (t[0] == "format") {
        if (t.size() < 2 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian"))
          fileError(name, where, "malformed PLY header: unknown format line");
        h.binary = t[1] != "ascii";
        h.bigEndian = t[1] == "binary_big_endian";
        sawFormat = true;
      } else if (t[0] == "element") {
        closeElement();
        if (t.size() != 3) fileError(name, where, "malformed PLY header: expected 'element <name> <count>'");
        const auto c = parseCount(t[2]);
        if (!c) fileError(name, where, "malformed PLY header: element count '", printable(t[2]), "' is not a non-negative integer");
        // A second element of the same name corrupted assimp's heap (fuzz/regressions/mesh).
        if (!elementNames.insert(t[1]).second)
          fileError(name, where, "malformed PLY header: element '", printable(t[1]), "' declared twice");
        // assimp reads the count as a 32-bit unsigned integer (wrapping above it), and
        // takes the word after "element TextureFile" as a file name, not a count: either
        // would give it another layout than the one checked here.
        if (*c > 0xffffffffu)
          fileError(name, where, "malformed PLY header: element count ", *c, " is above 2^32 - 1");
        if (t[1] == "TextureFile")
          fileError(name, where, "unsupported PLY header: an element named 'TextureFile'");
        // assimp 5.2 keeps one triangle per strip, and with a face element as well it
        // writes the strips' triangles past the end of the faces' array.
        if (t[1] == "tristrips")
          fileError(name, where, "unsupported PLY header: triangle strips (element 'tristrips')");
        element = t[1];
        count = *c;
        minBytes = 0;
        h.plyElements.push_back({element, count, {}});
      } else if (t[0] == "property") {
        if (element.empty()) fileError(name, where, "malformed PLY header: property before any element");
        if (t.size() >= 2 && t[1] == "list") {
          if (t.size() != 5 || ply::typeBytes(t[2]) == 0 || ply::typeBytes(t[3]) == 0)
            fileError(name, where, "malformed PLY header: expected 'property list <count type> <item type> <name>'");
          // The PLY format counts lists with an integer type. assimp would also take a
          // float count and convert it: a binary float count of 5e8 made it reserve 4 GB
          // for one list (fuzz finding, fuzz/regressions/mesh).
          if (t[2].find("float") != std::string::npos || t[2] == "double")
            fileError(name, where, "malformed PLY header: list count type '", t[2], "' is not an integer type");
          minBytes += h.binary ? static_cast<std::uint64_t>(ply::typeBytes(t[2])) : 2;  // the count; items may be 0
          h.plyElements.back().properties.push_back({t[2], t[3], t[4]});
        } else {
          if (t.size() != 3 || ply::typeBytes(t[1]) == 0)
            fileError(name, where, "malformed PLY header: expected 'property <type> <name>'");
          minBytes += h.binary ? static_cast<std::uint64_t>(ply::typeBytes(t[1])) : 2;  // "0 "
          h.plyElements.back().properties.push_back({"", t[1], t[2]});
        }
      } else if (t[0] == "end_header") {
        closeElement();
        ended = true;
        // Past its line end. Binary data after a \r\n end starts after the \n (assimp
        // drops a \n that starts binary data); ASCII data starts where assimp's reader
        // stands, on that \n, which its next line skips.
        h.headerBytes = pos + (h.binary && head[pos - 1] == '\r' && pos < head.size() && head[pos] == '\n' ? 1 : 0);
        h.headerLines = static_cast<std::uint64_t>(
            std::count(head.begin(), head.begin() + static_cast<std::ptrdiff_t>(std::min(h.headerBytes, head.size())), '\n'));
        break;
      } else {
        // The PLY header has no other keywords; assimp skipped unknown lines, which let
        // a damaged header reach its element reader.
        fileError(name, where, "malformed PLY header: unknown keyword '", printable(t[0]), "'");
      }
    }
    if (!ended)
      fileError(name, "", "malformed PLY header: no end_header in the first ",
                std::min<std::uint64_t>(fileSize, kMaxHeaderBytes), " bytes");
    if (!sawFormat) fileError(name, "", "malformed PLY header: no format line");
  } else {
    // OFF, read as assimp's OFFImporter reads it, with its own parsing functions:
    // comment and blank lines skipped, an optional [ST][C][N][4][n] prefix, the magic
    // "OFF" (optional: the format allows a file without it), then the vertex and face
    // counts (strtoul10: digits, wrapping at 2^32). assimp allocates both arrays from
    // them before reading a line, so they must fit the file. assimp reads a file as
    // OFF when it is named .off (fuzzing found a 25-byte headerless ".off" file with a
    // vertex count of 111111111111111 that made it allocate gigabytes), and by
    // signature (offCandidate); either way the counts are checked here.
    if (offCandidate(head, name)) {
      // assimp's TextFileToBuffer converts the text to UTF-8 first (ConvertToUTF8): a
      // UTF-8 byte-order mark is dropped, UTF-16 and UTF-32 text is converted.
      const auto u = [&](std::size_t i) { return i < head.size() ? static_cast<unsigned char>(head[i]) : 0u; };
      std::size_t bom = 0;
      if (u(0) == 0xEF && u(1) == 0xBB && u(2) == 0xBF) bom = 3;
      else if ((u(0) == 0xFF && u(1) == 0xFE) || (u(0) == 0xFE && u(1) == 0xFF) ||
               (u(0) == 0 && u(1) == 0 && u(2) == 0xFE && u(3) == 0xFF))
        fileError(name, "", "unsupported mesh: UTF-16 or UTF-32 text that assimp may read as OFF");
      const std::string text(head.substr(std::min(bom, head.size())));  // NUL-terminated, as TextFileToBuffer leaves it
      const char* car = text.c_str();
      const char* const end = car + text.size();
      const auto nextToken = [&] {
        Assimp::SkipSpacesAndLineEnd(&car);
        while (car < end && (*car == '#' || *car == '\n' || *car == '\r')) {
          Assimp::SkipLine(&car);
          Assimp::SkipSpacesAndLineEnd(&car);
        }
      };
      const auto left = [&] { return end - car; };
      // Comments or spaces that run to the end of the inspected head (the first
      // kMaxHeaderBytes of a larger file) hide the magic or the counts from this check
      // but not from assimp: refused when a token starts within 16 bytes of that end
      // (the longest magic, "STCN4nOFF", is 9 characters; a review found "OFF"
      // in the last bytes of the head, which then went unchecked).
      const bool cut = head.size() >= kMaxHeaderBytes && fileSize > head.size();
      const auto beyondHead = [&] {
        if (cut && left() <= 16) fileError(name, "", "unsupported OFF header: longer than ", head.size(), " bytes");
      };
      nextToken();
      beyondHead();
      if (left() > 2 && car[0] == 'S' && car[1] == 'T') car += 2;
      if (left() > 1 && car[0] == 'C') ++car;
      if (left() > 1 && car[0] == 'N') ++car;
      if (left() > 1 && car[0] == '4') ++car;
      const bool dimension = left() > 1 && car[0] == 'n';
      if (dimension) ++car;
      if (left() > 3 && car[0] == 'O' && car[1] == 'F' && car[2] == 'F') car += 3;
      nextToken();
      beyondHead();
      // Anything else but a digit here is an error for assimp, before it allocates.
      if (left() > 1 && *car >= '0' && *car <= '9') {
        if (dimension) {
          (void)Assimp::strtoul10(car, &car);
          nextToken();
        }
        nextToken();
        const unsigned nv = Assimp::strtoul10(car, &car);
        nextToken();
        const unsigned nf = Assimp::strtoul10(car, &car);
        nextToken();
        (void)Assimp::strtoul10(car, &car);  // the edge count
        nextToken();
        beyondHead();
        h.format = MeshHeader::Format::Off;
        h.vertices = nv;
        h.faces = nf;
        h.elements = static_cast<std::uint64_t>(nv) + nf;
        // "0 0 0\n" per vertex and "0\n" per face at the least.
        h.minDataBytes = 6u * static_cast<std::uint64_t>(nv) + 2u * static_cast<std::uint64_t>(nf);
        h.headerBytes = bom + static_cast<std::uint64_t>(car - text.c_str());  // where assimp's vertex lines start
      }
    }
  }
  if (h.format != MeshHeader::Format::Other &&
      static_cast<long double>(h.headerBytes) + static_cast<long double>(h.minDataBytes) > static_cast<long double>(fileSize))
    fileError(name, "", "malformed mesh: its header declares ", h.vertices, " vertices and ", h.faces,
              " faces, more than its ", fileSize, " bytes can hold");
  return h;
}

std::uint64_t estimateMeshLoadBytes(const MeshHeader& h, std::uint64_t fileSize) {
  // Measured with assimp 5.2 (Debian 12) and Penumbra's own copy: peak RSS growth
  // of the load was 29 MB for the ASCII bunny PLY (35,947 vertices and 69,451 faces
  // declared: 275 B per element), 41 MB for the binary 100k-face dragon PLY (270 B),
  // and 17.5 to 18 times the file size for OBJ files (bunny, buddha). The factors
  // below carry a margin of about 1.4.
  const long double bytes = h.format == MeshHeader::Format::Other
                          ? 25.0L * static_cast<long double>(fileSize)
                          : 400.0L * static_cast<long double>(h.elements) + 4.0L * static_cast<long double>(fileSize);
  return saturate(bytes);
}

MeshHeader readMeshHeader(const std::filesystem::path& path) {
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  return inspectMeshHeader(readHead(path, kMaxHeaderBytes), ec ? 0 : size, path.string());
}

std::uint64_t declaredVertexCount(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  try {
    const MeshHeader h = readMeshHeader(path);
    if (h.format != MeshHeader::Format::Other) return h.vertices;
  } catch (const InputError&) {
    return 0;
  }
  if (ext != ".obj") return 0;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::uint64_t n = 0;
  while (std::getline(in, line))
    if (line.size() > 2 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) ++n;
  return n;
}

LoadedMesh loadMesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  const std::string p = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fileError(p, "", "mesh file not found");
  if (!std::filesystem::is_regular_file(path, ec)) fileError(p, "", "mesh path is not a regular file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) fileError(p, "", "mesh file cannot be opened for reading");
    if (probe.peek() == std::ifstream::traits_type::eof()) fileError(p, "", "mesh file is empty");
  }
  // Before assimp allocates anything: a header whose counts the file cannot hold is
  // malformed (assimp trusts the counts and reserves memory for them), and a mesh
  // whose load would need more memory than the run may use is refused.
  const std::uint64_t fileSize = std::filesystem::file_size(path, ec);
  const MeshHeader header = readMeshHeader(path);
  const std::uint64_t limit = options.maxBytes ? options.maxBytes : defaultMemoryLimit();
  if (const std::uint64_t need = estimateMeshLoadBytes(header, fileSize); need > limit)
    fileError(p, "", "loading this mesh needs about ", formatBytes(need), " (estimated from its ",
              header.format == MeshHeader::Format::Other ? "size" : "header", "), above the memory limit max_memory=",
              formatBytes(limit));

  // The file's bytes: hashed for studies (they key their cells on it) and, for a PLY,
  // checked and given to assimp from memory.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) fileError(p, "", "mesh file could not be read");
  }
  const std::uint64_t contentHash = fnv1a64(bytes.data(), bytes.size(), kFnvOffset);
  // A PLY is checked record by record and assimp reads the rewritten file
  // (ply_data.h): only the vertex and face data Penumbra uses, in a layout the check
  // verified. Its face corners count towards the memory limit.
  ply::Rewritten ply;
  if (header.format == MeshHeader::Format::Ply) {
    ply = ply::rewrite(std::string_view(bytes).substr(std::min<std::size_t>(header.headerBytes, bytes.size())), header, p);
    const std::uint64_t need = estimateMeshLoadBytes(header, fileSize) + 64 * ply.listItems;
    if (need > limit)
      fileError(p, "", "loading this mesh needs about ", formatBytes(need), " (estimated from its data), above the memory limit max_memory=",
                formatBytes(limit));
  }
  if (header.format == MeshHeader::Format::Off) checkOffData(bytes, header, p);
  bytes = std::string();

  Assimp::Importer importer;
  // Points and lines are removed so only triangles (and polygons, triangulated)
  // remain. Normals are never generated: a mesh without them uses face normals.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices | aiProcess_SortByPType |
                         aiProcess_ValidateDataStructure;
  const aiScene* scene = nullptr;
  try {
    scene = header.format == MeshHeader::Format::Ply
                ? importer.ReadFileFromMemory(ply.bytes.data(), ply.bytes.size(), flags, "ply")
                : importer.ReadFile(p, flags);
  } catch (const std::exception& e) {
    fileError(p, "", "malformed mesh: ", e.what());
  }
  ply.bytes = std::string();  // assimp keeps its own copy of what it read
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
  info.contentHash = contentHash;  // of the file's bytes, not of the rewritten PLY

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
