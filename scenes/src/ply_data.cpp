// The PLY data walk and canonical header (ply_data.h). Why this exists: assimp's PLY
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

std::uint64_t checkBinary(std::string_view data, const MeshHeader& h, const std::string& name, std::uint64_t offset) {
  std::size_t pos = 0;
  std::uint64_t items = 0;
  const auto endsEarly = [&](const MeshHeader::PlyElement& e, std::uint64_t r) {
    fileError(name, "", "malformed PLY data: the file ends inside record ", r + 1, " of element '", e.name, "' (byte ",
              offset + pos, ")");
  };
  for (const auto& e : h.plyElements) {
    const std::vector<Property> props = propertiesOf(e);
    const bool fixed = std::none_of(props.begin(), props.end(), [](const Property& p) { return p.list; });
    if (fixed) {
      std::size_t recordBytes = 0;
      for (const auto& p : props) recordBytes += bytesOf(p.type);
      if (recordBytes > 0 && e.count > (data.size() - pos) / recordBytes) {
        const std::uint64_t r = (data.size() - pos) / recordBytes;
        pos += static_cast<std::size_t>(r) * recordBytes;
        endsEarly(e, r);
      }
      pos += static_cast<std::size_t>(e.count) * recordBytes;
      continue;
    }
    for (std::uint64_t r = 0; r < e.count; ++r) {
      for (const auto& p : props) {
        if (!p.list) {
          if (data.size() - pos < bytesOf(p.type)) endsEarly(e, r);
          pos += bytesOf(p.type);
          continue;
        }
        if (data.size() - pos < bytesOf(p.countType)) endsEarly(e, r);
        const std::uint64_t count = binaryCount(data.data() + pos, p.countType, h.bigEndian);
        const std::size_t countAt = pos;
        pos += bytesOf(p.countType);
        const std::size_t left = data.size() - pos;
        if (count > left / bytesOf(p.type))
          fileError(name, "", "malformed PLY data: record ", r + 1, " of element '", e.name, "' declares a list '",
                    *p.name, "' of ", count, " items (its count at byte ", offset + countAt, "), more than the ",
                    left, " bytes left in the file hold");
        pos += static_cast<std::size_t>(count) * bytesOf(p.type);
        items += count;
      }
    }
  }
  return items;
}

std::uint64_t checkAscii(std::string_view data, const MeshHeader& h, const std::string& name, std::uint64_t firstLine) {
  // Lines are cut as assimp's IOStreamBuffer::getNextLine cuts them: `pos` is where
  // its cache position is, just past the previous line's end character. A line ends
  // at any of \r \n \0 \f; a call that starts at one of them first skips through
  // the next \n (so a \r\n end is one end, and a blank line after a \n is skipped).
  std::size_t pos = 0;
  std::uint64_t lineNo = firstLine;  // the file's line number at `counted`
  std::size_t counted = 0;
  const auto lineAt = [&](std::size_t at) {
    lineNo += static_cast<std::uint64_t>(std::count(data.begin() + static_cast<std::ptrdiff_t>(counted),
                                                    data.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
    counted = at;
    return lineNo;
  };
  // That skip scans for the \n without a bound: past the end of assimp's 1 MiB block
  // when the \n is in the next one. Starting at a \n (the second half of a \r\n, or
  // a blank line) is safe; any other line end there is refused.
  const auto startIsSafe = [&] {
    if (pos < data.size() && isLineEnd(data[pos]) && data[pos] != '\n')
      fileError(name, std::to_string(lineAt(pos)),
                "malformed PLY data: a line starts with a carriage return, form feed or NUL character");
  };
  const auto nextLine = [&](std::string& line) {
    startIsSafe();
    if (pos < data.size() && data[pos] == '\n') ++pos;
    if (pos >= data.size()) return false;
    lineAt(pos);
    const std::size_t begin = pos;
    while (pos < data.size() && !isLineEnd(data[pos])) ++pos;
    if (pos >= data.size()) return false;  // unterminated: loadMesh ends the data with a line end
    line.assign(data.substr(begin, pos - begin));
    line += '\n';  // as getNextLine leaves it; c_str() adds the NUL that stops every parser
    ++pos;         // past its end character
    return true;
  };
  std::uint64_t items = 0;
  std::string line;
  // assimp reads the records of vertex and face (the only element names the canonical
  // header keeps) and skips the others' records, and those of an element without
  // properties, unread.
  const auto parsed = [](const MeshHeader::PlyElement& e) {
    return !e.properties.empty() && (e.name == "vertex" || e.name == "face");
  };
  for (const auto& e : h.plyElements) {
    const std::vector<Property> props = propertiesOf(e);
    const bool read = parsed(e);
    for (std::uint64_t r = 0; r < e.count; ++r) {
      if (!nextLine(line))
        fileError(name, std::to_string(lineNo), "malformed PLY data: the file ends before record ", r + 1, " of ",
                  e.count, " of element '", e.name, "'");
      if (!read) continue;
      const char* p = line.c_str();
      const char* const end = p + line.size() - 1;  // the '\n'
      const auto missing = [&](const Property& prop) {
        fileError(name, std::to_string(lineNo), "malformed PLY data: record ", r + 1, " of element '", e.name,
                  "' has no value for property '", *prop.name, "'");
      };
      try {
        for (std::size_t k = 0; k < props.size(); ++k) {
          const Property& prop = props[k];
          // assimp's SkipSpacesAndLineEnd after a value steps over the line's end;
          // a further value would then be read from stale bytes of its line buffer.
          if (p > end || !Assimp::SkipSpaces(&p)) missing(prop);
          if (prop.list) {
            std::uint64_t count = 0;
            p = parseValue(p, prop.countType, &count);
            // assimp sizes the list to `count` before reading it. A list of `count`
            // items needs `count` values on this line, at least a character each.
            const auto left = static_cast<std::uint64_t>(end - p);
            if (count > left)
              fileError(name, std::to_string(lineNo), "malformed PLY data: record ", r + 1, " of element '", e.name,
                        "' declares a list '", *prop.name, "' of ", count, " items, but its line has ", left,
                        " characters left");
            for (std::uint64_t i = 0; i < count; ++i) {
              if (!Assimp::SkipSpaces(&p)) missing(prop);
              p = parseValue(p, prop.type, nullptr);
            }
            items += count;
          } else {
            p = parseValue(p, prop.type, nullptr);
          }
          Assimp::SkipSpacesAndLineEnd(&p);
        }
      } catch (const NotANumber&) {
        fileError(name, std::to_string(lineNo), "malformed PLY data: record ", r + 1, " of element '", e.name,
                  "' has a value that is not a number");
      }
    }
  }
  // assimp reads one line past the last record.
  startIsSafe();
  return items;
}

}  // namespace

int typeBytes(std::string_view type) { return static_cast<int>(bytesOf(parseType(type))); }

std::string canonicalHeader(const MeshHeader& h, const std::string& name) {
  std::string out = "ply\nformat ";
  out += !h.binary ? "ascii" : h.bigEndian ? "binary_big_endian" : "binary_little_endian";
  out += " 1.0\n";
  int unused = 0;
  for (const auto& e : h.plyElements) {
    const bool vertex = e.name == "vertex", face = e.name == "face";
    // assimp's ParseElement reads an unknown element's count from the start of its
    // *name* ("element junk 5" has 0 records for it), so the name given starts with
    // the count. Names other than vertex and face are not given: assimp would make
    // materials (5 KB each) or keep edges from them, which Penumbra does not use.
    const std::string count = std::to_string(e.count);
    out += "element " + (vertex || face ? e.name : count + "unused" + std::to_string(unused++)) + " " + count + "\n";
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const auto& p = e.properties[k];
      // Only the properties Penumbra reads keep their names: assimp's other semantics
      // (texture coordinates, colours, material indices) have crashed it (a texcoord
      // list without vertex indices reads through a null pointer).
      const bool used = (vertex && (p.name == "x" || p.name == "y" || p.name == "z" || p.name == "nx" ||
                                    p.name == "ny" || p.name == "nz")) ||
                        (face && (p.name == "vertex_indices" || p.name == "vertex_index"));
      const std::string pname = used ? p.name : "unused" + std::to_string(k);
      out += p.countType.empty() ? "property " + p.type + " " + pname + "\n"
                                 : "property list " + p.countType + " " + p.type + " " + pname + "\n";
    }
  }
  // Binary: assimp drops a \n that starts the data (meant for \r\n headers); this one
  // is the one it drops, so that it reads the data from its first byte.
  out += h.binary ? "end_header\n\n" : "end_header\n";
  // The header must end well inside assimp's first 1 MiB block (with a header of
  // exactly one block its binary reader dereferenced an empty buffer).
  constexpr std::size_t kMaxCanonicalHeader = 256 * 1024;
  if (out.size() > kMaxCanonicalHeader)
    fileError(name, "", "unsupported PLY header: more than ", kMaxCanonicalHeader / 1024, " KiB of elements and properties");
  return out;
}

std::uint64_t checkData(std::string_view data, const MeshHeader& header, const std::string& name) {
  return header.binary ? checkBinary(data, header, name, header.headerBytes)
                       : checkAscii(data, header, name, header.headerLines + 1);
}

}  // namespace penumbra::ply
