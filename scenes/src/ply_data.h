// Internal to penumbra_scenes: the PLY check and rewrite that loadMesh runs before
// assimp reads a PLY (mesh.cpp). Not installed.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "penumbra/scenes/mesh.h"

namespace penumbra::ply {

/// Bytes of one PLY scalar type named as in a header (char, uint8, float32, ...); 0 if
/// the name is not one both Penumbra and assimp know.
int typeBytes(std::string_view type);

/// Faces with more corners are refused: assimp triangulates a polygon by ear clipping,
/// in time quadratic in its corners (a 32767-corner face took about a second).
inline constexpr std::uint64_t kMaxFaceCorners = 64;

/// What assimp is given for a PLY, and what the walk counted.
struct Rewritten {
  std::string bytes;           // a complete PLY file
  std::uint64_t listItems = 0;  // face corners kept
};

/// Walks `data` (the file's bytes after its header) record by record and builds the
/// PLY file assimp reads instead of the original: the same format, a header of the
/// vertex and face elements only, with only the properties Penumbra uses (vertex
/// x y z nx ny nz, face vertex_indices / vertex_index lists), and their values
/// (binary: the same bytes; ASCII: the same number text, one record per line).
/// assimp trusts a PLY: it sizes each list from the count it reads before reading
/// it, reads an unknown element's count from its name, skips unknown records at a
/// cost of a 1 MiB copy each, and crashed on semantics Penumbra does not use; it is
/// given only what was checked here. Throws InputError naming `name` where the data
/// does not follow `header`:
///  * binary: a record runs past the end of the file, or a list's count needs more
///    bytes than are left;
///  * ASCII: a record's line lacks a value or has a real value that is not a number, a
///    list's count exceeds the characters left on its line, or the file ends before
///    the last record;
///  * a face with more than kMaxFaceCorners corners, or float corner indices.
/// ASCII lines are cut, and values read, as assimp's reader does (IOStreamBuffer::
/// getNextLine, assimp/fast_atof.h), so that a file means what it meant to assimp.
Rewritten rewrite(std::string_view data, const MeshHeader& header, const std::string& name);

}  // namespace penumbra::ply
