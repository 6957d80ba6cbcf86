// The PLY record walk and the rewritten file assimp reads (ply_data.h). Why this exists: assimp's PLY
// reader trusts the data. It sizes every list from the count it reads before reading
// the items, so one bad count makes it allocate up to 2^32 items (fuzzing found a
// binary list whose float count made it reserve 4 GB). The header check in mesh.cpp
// bounds the declared records by the file size; this walk bounds the lists, by
// reading the data exactly where assimp will read it.
#include "ply_data.h"

#include <assimp/defs.h>
#include <assimp/fast_atof.h>
#include <assimp/ParsingUtils.h>

#include <algorithm>
#include <cstring>

#include "penumbra/core/error.h"

namespace penumbra::ply {

namespace {

enum class Type { Char, UChar, Short, UShort, Int, UInt, Float, Double, Invalid };

// The names assimp's PLY::Property::ParseDataType accepts (it matches whole tokens,
// case-sensitively), less "double64", which Penumbra's header check never accepted.
Type parseType(std::string_view t) {
  if (t == "char" || t == "int8") return Type::Char;
  if (t == "uchar" || t == "uint8") return Type::UChar;
  if (t == "short" || t == "int16") return Type::Short;
  if (t == "ushort" || t == "uint16") return Type::UShort;
  if (t == "int" || t == "int32") return Type::Int;
  if (t == "uint" || t == "uint32") return Type::UInt;
  if (t == "float" || t == "float32") return Type::Float;
  if (t == "double" || t == "float64") return Type::Double;
  return Type::Invalid;
}

std::size_t bytesOf(Type t) {
  switch (t) {
    case Type::Char: case Type::UChar: return 1;
    case Type::Short: case Type::UShort: return 2;
    case Type::Int: case Type::UInt: case Type::Float: return 4;
    case Type::Double: return 8;
    case Type::Invalid: break;
  }
  return 0;
}

bool isSigned(Type t) { return t == Type::Char || t == Type::Short || t == Type::Int; }

struct Property {
  bool list = false;
  Type countType = Type::Invalid;
  Type type = Type::Invalid;
  const std::string* name = nullptr;
};

std::vector<Property> propertiesOf(const MeshHeader::PlyElement& e) {
  std::vector<Property> out;
  out.reserve(e.properties.size());
  for (const auto& p : e.properties)
    out.push_back({!p.countType.empty(), p.countType.empty() ? Type::Invalid : parseType(p.countType), parseType(p.type), &p.name});
  return out;
}

// A list count as assimp's PropertyInstance::ConvertTo<unsigned int> makes it: a
// signed count is converted to unsigned, so -1 is 4294967295.
std::uint64_t binaryCount(const char* p, Type t, bool bigEndian) {
  unsigned char b[4] = {0, 0, 0, 0};
  const std::size_t n = bytesOf(t);
  for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<unsigned char>(p[bigEndian ? n - 1 - i : i]);
  std::uint32_t u = std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  if (isSigned(t)) {
    // Sign-extend to 32 bits, then reinterpret as unsigned, as assimp does.
    const unsigned shift = static_cast<unsigned>(32 - 8 * n);
    u = static_cast<std::uint32_t>(static_cast<std::int32_t>(u << shift) >> shift);
  }
  return u;
}

// Thrown by assimp's fast_atoreal_move where assimp throws DeadlyImportError (a
// value that is not a number): assimp then abandons the file, and so does the walk.
struct NotANumber {
  template <typename... Args>
  explicit NotANumber(Args&&...) {}
};

// Consumes one ASCII value as assimp's PropertyInstance::ParseValue does.
const char* parseValue(const char* p, Type t, std::uint64_t* asCount) {
  switch (t) {
    case Type::UInt: case Type::UShort: case Type::UChar: {
      const unsigned v = Assimp::strtoul10(p, &p);
      if (asCount) *asCount = v;
      return p;
    }
    case Type::Int: case Type::Short: case Type::Char: {
      // Assimp::strtol10, with its negation done in unsigned arithmetic: the same bits,
      // without its signed overflow for "-2147483648".
      const bool negative = *p == '-';
      if (negative || *p == '+') ++p;
      const unsigned v = Assimp::strtoul10(p, &p);
      if (asCount) *asCount = negative ? 0u - v : v;
      return p;
    }
    case Type::Float: {
      ai_real f = 0;
      return Assimp::fast_atoreal_move<ai_real, NotANumber>(p, f);
    }
    case Type::Double: {
      double d = 0;
      return Assimp::fast_atoreal_move<double, NotANumber>(p, d);
    }
    case Type::Invalid: break;
  }
  return p;
}

bool isLineEnd(char c) { return c == '\r' || c == '\n' || c == '\0' || c == '\f'; }

bool keptProperty(const std::string& element, const MeshHeader::PlyProperty& p) {
  if (element == "vertex")
    return p.countType.empty() && (p.name == "x" || p.name == "y" || p.name == "z" || p.name == "nx" || p.name == "ny" ||
                                   p.name == "nz");
  if (element == "face") return !p.countType.empty() && (p.name == "vertex_indices" || p.name == "vertex_index");
  return false;
}

/// vertex and face, when they have a property that is kept: an element without one is
/// left out (its records would be empty lines, which assimp's reader skips in pairs).
bool keptElement(const MeshHeader::PlyElement& e) {
  return (e.name == "vertex" || e.name == "face") &&
         std::any_of(e.properties.begin(), e.properties.end(), [&](const auto& p) { return keptProperty(e.name, p); });
}

std::string rewrittenHeader(const MeshHeader& h) {
  std::string out = "ply\nformat ";
  out += !h.binary ? "ascii" : h.bigEndian ? "binary_big_endian" : "binary_little_endian";
  out += " 1.0\n";
  for (const auto& e : h.plyElements) {
    if (!keptElement(e)) continue;
    out += "element " + e.name + " " + std::to_string(e.count) + "\n";
    for (const auto& p : e.properties)
      if (keptProperty(e.name, p))
        out += p.countType.empty() ? "property " + p.type + " " + p.name + "\n"
                                   : "property list " + p.countType + " " + p.type + " " + p.name + "\n";
  }
  // Binary: assimp drops a \n that starts the data (meant for \r\n headers); this one
  // is the one it drops.
  out += h.binary ? "end_header\n\n" : "end_header\n";
  return out;
}

void checkCorners(const std::string& name, const std::string& where, const MeshHeader::PlyElement& e, std::uint64_t r,
                  std::uint64_t count) {
  // A face of no corners fails an internal check of assimp's triangulation.
  if (count == 0)
    fileError(name, where, "malformed PLY data: record ", r + 1, " of element '", e.name, "' is a face of no corners");
  if (count > kMaxFaceCorners)
    fileError(name, where, "unsupported PLY data: record ", r + 1, " of element '", e.name, "' is a face of ", count,
              " corners, more than ", kMaxFaceCorners, " (assimp's triangulation of a polygon is quadratic in its corners)");
}

void rewriteBinary(std::string_view data, const MeshHeader& h, const std::string& name, Rewritten& out) {
  const std::uint64_t offset = h.headerBytes;
  std::size_t pos = 0;
  const auto endsEarly = [&](const MeshHeader::PlyElement& e, std::uint64_t r) {
    fileError(name, "", "malformed PLY data: the file ends inside record ", r + 1, " of element '", e.name, "' (byte ",
              offset + pos, ")");
  };
  for (const auto& e : h.plyElements) {
    const std::vector<Property> props = propertiesOf(e);
    std::vector<char> keep;
    for (const auto& p : e.properties) keep.push_back(keptElement(e) && keptProperty(e.name, p));
    for (std::uint64_t r = 0; r < e.count; ++r) {
      for (std::size_t k = 0; k < props.size(); ++k) {
        const Property& p = props[k];
        const std::size_t begin = pos;
        if (!p.list) {
          if (data.size() - pos < bytesOf(p.type)) endsEarly(e, r);
          pos += bytesOf(p.type);
        } else {
          if (data.size() - pos < bytesOf(p.countType)) endsEarly(e, r);
          const std::uint64_t count = binaryCount(data.data() + pos, p.countType, h.bigEndian);
          pos += bytesOf(p.countType);
          const std::size_t left = data.size() - pos;
          if (count > left / bytesOf(p.type))
            fileError(name, "", "malformed PLY data: record ", r + 1, " of element '", e.name, "' declares a list '",
                      *p.name, "' of ", count, " items (its count at byte ", offset + begin, "), more than the ", left,
                      " bytes left in the file hold");
          pos += static_cast<std::size_t>(count) * bytesOf(p.type);
          if (keep[k]) {
            checkCorners(name, "", e, r, count);
            out.listItems += count;
          }
        }
        if (keep[k]) out.bytes.append(data.substr(begin, pos - begin));
      }
    }
  }
}

/// The text of one value for the rewritten line: an integer as the 32 bits assimp read
/// (unsigned: its strtol10 reads them back as the same int, without negating INT_MIN;
/// its parser may have consumed nothing, which reads 0), a real number as its text,
/// which must read back to the same value and length: fast_atoreal_move consumes
/// nothing of a mantissa that overflows ("99999999999999999999"), and such a span would
/// lose the value. False for a real number that does not read back.
bool appendValue(std::string& line, Type t, const char* from, const char* to, std::uint64_t asInt) {
  if (!line.empty()) line += ' ';
  if (t == Type::Float || t == Type::Double) {
    const std::string text(from, to);
    if (text.empty()) return false;
    const std::string probe = text + ' ';
    const char* end = nullptr;
    bool same = false;
    if (t == Type::Float) {
      ai_real a = 0, b = 0;
      end = Assimp::fast_atoreal_move<ai_real, NotANumber>(probe.c_str(), a);
      (void)Assimp::fast_atoreal_move<ai_real, NotANumber>(from, b);
      same = std::memcmp(&a, &b, sizeof a) == 0;
    } else {
      double a = 0, b = 0;
      end = Assimp::fast_atoreal_move<double, NotANumber>(probe.c_str(), a);
      (void)Assimp::fast_atoreal_move<double, NotANumber>(from, b);
      same = std::memcmp(&a, &b, sizeof a) == 0;
    }
    if (end != probe.c_str() + text.size() || !same) return false;
    line += text;
  } else {
    line += std::to_string(static_cast<std::uint32_t>(asInt));
  }
  return true;
}

void rewriteAscii(std::string_view data, const MeshHeader& h, const std::string& name, Rewritten& out) {
  // Lines are cut as assimp's IOStreamBuffer::getNextLine cuts them: `pos` is where
  // its cache position is, just past the previous line's end character. A line ends
  // at any of \r \n \0 \f; a call that starts at one of them first skips through
  // the next \n (so a \r\n end is one end, and a blank line after a \n is skipped).
  std::size_t pos = 0;
  std::uint64_t lineNo = h.headerLines + 1;  // the file's line number at `counted`
  std::size_t counted = 0;
  const auto lineAt = [&](std::size_t at) {
    lineNo += static_cast<std::uint64_t>(std::count(data.begin() + static_cast<std::ptrdiff_t>(counted),
                                                    data.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
    counted = at;
    return lineNo;
  };
  std::string line;
  const auto nextLine = [&] {
    if (pos < data.size() && isLineEnd(data[pos])) {
      const std::size_t nl = data.find('\n', pos);
      if (nl == std::string_view::npos) return false;
      pos = nl + 1;
    }
    if (pos >= data.size()) return false;
    lineAt(pos);
    const std::size_t begin = pos;
    while (pos < data.size() && !isLineEnd(data[pos])) ++pos;
    // The last line may have no end; assimp's buffer then held stale bytes after it,
    // here it ends there.
    line.assign(data.substr(begin, pos - begin));
    line += '\n';  // as getNextLine leaves it; c_str() adds the NUL that stops every parser
    if (pos < data.size()) ++pos;  // past its end character
    return true;
  };
  std::string record;
  for (const auto& e : h.plyElements) {
    const std::vector<Property> props = propertiesOf(e);
    // assimp reads the records of the elements it knows and skips the others unread;
    // only vertex and face records are read here, and given to assimp.
    const bool read = keptElement(e);
    for (std::uint64_t r = 0; r < e.count; ++r) {
      if (!nextLine())
        fileError(name, std::to_string(lineNo), "malformed PLY data: the file ends before record ", r + 1, " of ",
                  e.count, " of element '", e.name, "'");
      if (!read) continue;
      const std::string where = std::to_string(lineNo);
      const char* p = line.c_str();
      const char* const end = p + line.size() - 1;  // the '\n'
      const auto missing = [&](const Property& prop) {
        fileError(name, where, "malformed PLY data: record ", r + 1, " of element '", e.name,
                  "' has no value for property '", *prop.name, "'");
      };
      const auto unreadable = [&](const Property& prop) {
        fileError(name, where, "malformed PLY data: record ", r + 1, " of element '", e.name, "': a value of property '",
                  *prop.name, "' is a number assimp does not read whole (too many digits?)");
      };
      record.clear();
      try {
        for (std::size_t k = 0; k < props.size(); ++k) {
          const Property& prop = props[k];
          const bool kept = keptProperty(e.name, e.properties[k]);
          // After a value, assimp's SkipSpacesAndLineEnd steps over the line's end; a
          // further value would then be read from stale bytes of its line buffer.
          if (p > end || !Assimp::SkipSpaces(&p)) missing(prop);
          if (prop.list) {
            std::uint64_t count = 0;
            const char* from = p;
            p = parseValue(p, prop.countType, &count);
            // assimp sizes the list to `count` before it reads the items; each item
            // takes at least a character of this line.
            const auto left = static_cast<std::uint64_t>(end - p);
            if (count > left)
              fileError(name, where, "malformed PLY data: record ", r + 1, " of element '", e.name,
                        "' declares a list '", *prop.name, "' of ", count, " items, but its line has ", left,
                        " characters left");
            if (kept) {
              checkCorners(name, where, e, r, count);
              out.listItems += count;
              (void)appendValue(record, prop.countType, from, p, count);
            }
            for (std::uint64_t i = 0; i < count; ++i) {
              if (!Assimp::SkipSpaces(&p)) missing(prop);
              std::uint64_t v = 0;
              from = p;
              p = parseValue(p, prop.type, &v);
              if (kept && !appendValue(record, prop.type, from, p, v)) unreadable(prop);
            }
          } else {
            std::uint64_t v = 0;
            const char* from = p;
            p = parseValue(p, prop.type, &v);
            if (kept && !appendValue(record, prop.type, from, p, v)) unreadable(prop);
          }
          Assimp::SkipSpacesAndLineEnd(&p);
        }
      } catch (const NotANumber&) {
        fileError(name, where, "malformed PLY data: record ", r + 1, " of element '", e.name,
                  "' has a value that is not a number");
      }
      out.bytes += record;
      out.bytes += '\n';
    }
  }
}

}  // namespace

int typeBytes(std::string_view type) { return static_cast<int>(bytesOf(parseType(type))); }

Rewritten rewrite(std::string_view data, const MeshHeader& header, const std::string& name) {
  for (const auto& e : header.plyElements)
    for (const auto& p : e.properties)
      if (keptElement(e) && keptProperty(e.name, p) && e.name == "face" &&
          (parseType(p.type) == Type::Float || parseType(p.type) == Type::Double))
        fileError(name, "", "malformed PLY header: face corner indices '", p.name, "' of the real type '", p.type, "'");
  Rewritten out;
  out.bytes = rewrittenHeader(header);
  if (header.binary) rewriteBinary(data, header, name, out);
  else rewriteAscii(data, header, name, out);
  return out;
}

}  // namespace penumbra::ply
