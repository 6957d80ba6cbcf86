// Built-in primitives, in object space. All are counter-clockwise seen from the
// outside (from the inside for an `inward` box) and carry exact vertex normals.
#pragma once

#include "penumbra/scenes/mesh.h"

namespace penumbra {

/// Rectangle in the y = 0 plane, centred at the origin, normal +y. `sizeX` along
/// x, `sizeZ` along z, split into subdivisions × subdivisions quads.
TriangleMesh makePlane(float sizeX, float sizeZ, int subdivisions = 1);

/// Axis-aligned box centred at the origin with the given full extents. Faces have
/// their own vertices, so normals are flat. `inward` flips winding and normals, for
/// rooms seen from the inside.
TriangleMesh makeBox(const glm::vec3& size, bool inward = false);

/// UV sphere centred at the origin: `segments` around y, `rings` from pole to pole.
TriangleMesh makeSphere(float radius, int segments = 32, int rings = 16);

}  // namespace penumbra
