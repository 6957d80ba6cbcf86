// Internal to penumbra_scenes: the PLY data check and the canonical header that
// loadMesh gives assimp (mesh.cpp). Not installed.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "penumbra/scenes/mesh.h"

namespace penumbra::ply {

/// Bytes of one PLY scalar type named as in a header (char, uint8, float32, ...); 0 if
/// the name is not one both Penumbra and assimp know.
int typeBytes(std::string_view type);

/// The header as assimp is given it: "ply", the format line, then each element and
/// its properties, one space between tokens, "\n" line ends, no comments; elements
/// other than vertex and face, and properties other than x y z nx ny nz (vertex) and
/// vertex_indices / vertex_index (face), under unused names; a binary header ends with
/// an extra \n, which assimp drops. assimp's header reader misreads comments between
/// properties (it ends the element there), reads an unknown element's count from its
/// name, and crashes on some semantics Penumbra does not use; with this header it reads
/// exactly the layout checkData verified. Throws InputError naming `name` for a header
/// of more than 256 KiB.
std::string canonicalHeader(const MeshHeader& header, const std::string& name);

/// Walks `data` (the file's bytes after its header) as assimp's PLY reader will, and
/// throws InputError naming `name` where it does not follow `header`:
///  * binary: a record runs past the end of the file, or a list's count needs more
///    bytes than are left (assimp sizes the list before it reads it);
///  * ASCII: a record's line lacks a value or has one that is not a number, a list's
///    count exceeds the characters left on its line, a line starts with \r, \f or
///    \0, or the file ends before the last record.
/// ASCII values are consumed with assimp's own number parsers (assimp/fast_atof.h),
/// so that the walk and assimp agree on where each value ends. Returns the number of
/// list items in the file.
std::uint64_t checkData(std::string_view data, const MeshHeader& header, const std::string& name);

}  // namespace penumbra::ply
