// Scene description: objects, camera, lights and animation, as read from a JSON
// scene file (format: docs/scenes.md).
//
// Conventions (shared by every library; see docs/architecture.md)
//  * World space ("ws") is right-handed with +y up. Lengths are in scene units;
//    nothing in Penumbra assumes metres. Angles in scene files are degrees.
//  * A view (camera or light) looks along its `forward` axis; its image x axis is
//    `right = normalize(forward × upHint)` and its image y axis points *down* along
//    -up (row 0 is the top row, as in PNG/EXR).
//  * A light faces along its normal: it emits into the half-space
//    dot(p - wsPosition, wsNormal) > 0. A directional light (a sun) has no
//    position: its normal is the direction its light travels, and it lights every
//    point from the direction -wsNormal.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/core/hash.h"
#include "penumbra/core/sampling.h"
#include "penumbra/scenes/mesh.h"

namespace penumbra {

/// An orthonormal right-handed basis: right = forward × up, up = right × forward.
struct Basis {
  glm::dvec3 forward{0, 0, -1}, right{1, 0, 0}, up{0, 1, 0};
};

/// Basis looking along `forward` with `upHint` as the approximate up. When the two
/// are (nearly) parallel (|cos| > 0.999) the hint falls back to +y, then -z, so the
/// result is always well defined. `forward` need not be normalised but must be nonzero.
Basis makeBasis(const glm::dvec3& forward, const glm::dvec3& upHint);

/// Object-to-world transform. M = T · Rz · Ry · Rx · S: scale first, then rotate
/// about x, then y, then z (degrees), then translate.
struct Transform {
  glm::vec3 translate{0.0f};
  glm::vec3 rotateDeg{0.0f};
  glm::vec3 scale{1.0f};

  [[nodiscard]] glm::dmat4 matrix() const;
};

/// Perspective and Orthographic come from scene files; General is a full 4x4
/// projective light view built by an algorithm (warped and cropped maps: PSM,
/// LiSPSM, cascades, adaptive pages; raster/view.h), never read from a file.
enum class ProjectionKind { Perspective, Orthographic, General };

/// What a directional light's map is fitted to.
enum class MapFit {
  View,   // the camera's view samples (every visible receiver), extruded towards the light to the scene bounds
  Scene,  // the whole scene's bounds
};

struct Camera {
  glm::vec3 wsPosition{0.0f, 1.0f, 5.0f};
  glm::vec3 wsLookAt{0.0f};
  glm::vec3 wsUp{0.0f, 1.0f, 0.0f};
  float fovYDeg = 45.0f;  // full vertical field of view, degrees, in (0, 180)
  int width = 640;        // pixels, 1..16384
  int height = 480;       // pixels, 1..16384
  float nearPlane = 0.0f;  // scene units; 0 = automatic (1e-4 × scene diameter)
  /// Where the viewer looks, in normalised screen coordinates: x from 0 (left edge) to
  /// 1 (right edge), y from 0 (top) to 1 (bottom). The image centre by default. Only
  /// the periphery term of projection-shadow priorities reads it (shadows/projection_shadows.h).
  glm::vec2 gaze{0.5f, 0.5f};
};

/// Rect, Disk, Point or Directional (the emitter shapes of core/sampling.h).
using LightShape = EmitterShape;

/// Settings of a light's light-space map (shadow map).
struct LightMapSettings {
  int width = 1024;   // texels, 1..16384
  int height = 1024;  // texels, 1..16384
  ProjectionKind projection = ProjectionKind::Perspective;
  float fovDeg = 0.0f;     // perspective: full vertical field of view, degrees (horizontal from the map's aspect); 0 = spot cone or 90
  glm::vec2 extent{0.0f};  // orthographic: world width/height of the map; 0 = fit the scene bounds
  float nearPlane = 0.0f;  // scene units; 0 = automatic (1e-4 × scene diameter)
  float farPlane = 0.0f;   // orthographic only; 0 = automatic (past the scene bounds)
  MapFit fit = MapFit::View;  // directional lights only (their map is orthographic, fitted)
};

/// Where a shadow kernel's central light ray comes from: the emitter's centre, or a
/// direction for a directional light (a point at infinity).
struct LightCentre {
  glm::dvec3 ws{0.0};       // centre (finite), or the unit direction towards the light (at infinity)
  bool atInfinity = false;
  LightCentre() = default;
  /// A finite light centre (implicit, so kernels keep taking a position).
  LightCentre(const glm::dvec3& wsCentre) : ws(wsCentre) {}  // NOLINT(google-explicit-constructor)
  static LightCentre direction(const glm::dvec3& wsToLight) {
    LightCentre c;
    c.ws = wsToLight;
    c.atInfinity = true;
    return c;
  }
  /// From p towards the light: ws - p (not normalised) for a finite light; the unit
  /// direction for a directional one.
  [[nodiscard]] glm::dvec3 toLight(const glm::dvec3& p) const { return atInfinity ? ws : ws - p; }
};

struct Light {
  std::string name;
  LightShape shape = LightShape::Rect;
  glm::vec3 wsPosition{0.0f, 2.0f, 0.0f};  // centre of the emitter; unused (0) for directional lights
  glm::vec3 wsNormal{0.0f, -1.0f, 0.0f};   // unit direction the light faces (directional: travels)
  std::optional<glm::vec3> wsLookAt;       // when set, wsNormal is derived from it every frame
  glm::vec3 wsUpHint{0.0f, 1.0f, 0.0f};    // orients the rect and the map's image rows
  glm::vec2 size{0.0f};  // Rect: world width (along right) and height (along up); Disk: x = radius
  float spotFovDeg = 0.0f;  // Point: full cone angle in degrees; 0 = no cone (lights its half-space)
  float angularDiameterDeg = 0.0f;  // Directional: full angle the sun subtends, degrees, in [0, 20)
  glm::vec3 intensity{1.0f};  // linear RGB radiance scale; see shadows/shading.h
  LightMapSettings map;

  [[nodiscard]] Basis basis() const { return makeBasis(glm::dvec3(wsNormal), glm::dvec3(wsUpHint)); }
  [[nodiscard]] bool directional() const { return shape == LightShape::Directional; }
  /// The centre the kernels aim at: wsPosition, or -wsNormal at infinity.
  [[nodiscard]] LightCentre centre() const {
    return directional() ? LightCentre::direction(-glm::dvec3(wsNormal)) : LightCentre(glm::dvec3(wsPosition));
  }
  /// "rect", "disk", "spot", "point" or "directional", as in scene files.
  [[nodiscard]] const char* typeName() const;
  /// The emitting surface, for light sampling (core/sampling.h).
  [[nodiscard]] Emitter emitter() const;
  /// Emitter area in scene units squared (0 for point and directional lights).
  [[nodiscard]] double area() const;
  /// Largest extent of the emitter: rect diagonal, disk diameter, 0 for points and
  /// directional lights.
  [[nodiscard]] double worldSize() const;
};

/// A receiver plane in object space: the plane through `osPoint` with unit normal
/// `osNormal`. Projection shadows (shadows/projection_shadows.h) fall only on the
/// triangles of the marked object that lie in this plane (docs/scenes.md: the
/// `receiver` key of a plane, quad or box primitive).
struct ReceiverMark {
  glm::vec3 osPoint{0.0f};
  glm::vec3 osNormal{0.0f, 1.0f, 0.0f};
  std::string face;  // "plane" for plane/quad primitives, else the box face ("-y", "+x", ...)
};

struct Object {
  std::string name;
  std::shared_ptr<const TriangleMesh> mesh;  // object space
  Transform transform;
  glm::vec3 albedo{0.8f};  // linear RGB in [0,1]
  std::string source;      // "mesh <path>" or "primitive <kind>", for reports
  std::optional<ReceiverMark> receiver;  // set when the scene file marks the object as a receiver
};

enum class Interpolation { Linear, Smooth };

/// One animated property value at one frame.
struct Keyframe {
  int frame = 0;
  std::map<std::string, glm::vec3> values;  // property name -> value
};

/// Keys for one object or light. Properties: objects "translate", "rotate_deg",
/// "scale"; lights "position", "look_at", "normal"; directional lights "direction".
struct Track {
  enum class Target { Object, Light } target = Target::Object;
  std::size_t index = 0;  // into Scene::objects or Scene::lights
  Interpolation interpolation = Interpolation::Linear;
  std::vector<Keyframe> keys;  // sorted by frame, strictly increasing, same properties
};

struct Animation {
  int frameCount = 1;
  std::vector<Track> tracks;
};

struct Scene {
  std::filesystem::path path;  // file it came from; empty for scenes built in code
  std::string name;
  std::string description;
  std::uint64_t contentHash = 0;  // FNV-1a 64 of the scene file's bytes
  std::uint64_t inputsHash = 0;   // the scene file's bytes and every loaded mesh file's bytes, in load order
  Camera camera;
  float ambient = 0.03f;         // ambient term added to every lit surface, linear
  glm::vec3 background{0.02f};   // linear RGB of pixels with no surface
  std::vector<Object> objects;
  std::vector<Light> lights;
  Animation animation;
  std::vector<MeshInfo> meshes;  // one per loaded mesh file

  [[nodiscard]] int frameCount() const { return animation.frameCount; }
  /// The scene with every animated property evaluated at `frame`.
  /// Throws InputError if frame is outside [0, frameCount()).
  [[nodiscard]] Scene atFrame(int frame) const;
};

/// All objects flattened into one world-space triangle list. The global triangle
/// id used by view samples and light maps is an index into `triangles`.
struct WorldGeometry {
  std::vector<glm::vec3> wsPositions;
  std::vector<glm::vec3> wsNormals;   // same size as wsPositions; (0,0,0) = no vertex normal
  std::vector<glm::uvec3> triangles;  // indices into wsPositions
  std::vector<std::uint32_t> triObject;  // object index of each triangle
  glm::vec3 boundsMin{0.0f}, boundsMax{0.0f};

  [[nodiscard]] double diameter() const { return glm::length(glm::dvec3(boundsMax - boundsMin)); }
};

/// A receiver plane in world space at the scene's current frame.
struct ReceiverPlane {
  std::size_t object = 0;  // index into Scene::objects
  glm::dvec3 wsPoint{0.0};
  glm::dvec3 wsNormal{0.0, 1.0, 0.0};  // unit; its sign is the object's, not the light's side
};

/// The receiver planes of `scene` (evaluated at a frame), in object order.
std::vector<ReceiverPlane> receiverPlanes(const Scene& scene);

inline constexpr std::int32_t kNoReceiver = -1;

/// For every triangle of `world` (built from `scene`), the index into `receivers` of
/// the receiver it belongs to: a triangle of a receiver's object whose three vertices
/// lie within 1e-5 x max(1, world diameter) of the receiver's plane. kNoReceiver for
/// every other triangle.
std::vector<std::int32_t> receiverTriangles(const Scene& scene, const WorldGeometry& world,
                                            const std::vector<ReceiverPlane>& receivers);

/// Transforms every object of `scene` to world space. Reuses `out`'s storage, so
/// calling it once per frame does not allocate after the first frame.
void buildWorldGeometry(const Scene& scene, WorldGeometry& out);

/// The largest magnitude of any number in a scene file (positions, sizes, scales,
/// planes, angles...). Each value is read as a double and used as a float; bounding
/// it keeps every value finite as a float and every product of a few of them (world
/// positions, light samples, ray directions) far from overflow. The scene reader
/// (JsonNode) checks every number against kMaxJsonValue, which equals it.
inline constexpr double kMaxSceneValue = 1e9;
/// World-space coordinates of geometry and light emitters stay within
/// +-kMaxSceneExtent at every frame (Embree refuses rays beyond 1.8e18; the
/// rasterizer's clip-space arithmetic needs finite values).
inline constexpr double kMaxSceneExtent = 1e9;
/// Smallest field of view of a camera, spot cone or perspective map, degrees.
inline constexpr double kMinFovDeg = 0.01;

/// How a scene file is loaded.
struct SceneLoadOptions {
  /// Memory the scene's geometry may take while it is loaded (each mesh's load
  /// estimate, then every mesh and primitive), bytes; 0 = defaultMemoryLimit()
  /// (core/memory.h). Exceeding it is an InputError naming the object.
  std::uint64_t maxBytes = 0;
  /// Loads the file of a "mesh" entry; empty = loadMesh. Fuzzers substitute small
  /// in-memory meshes; a study runner may share loaded meshes between cells.
  std::function<LoadedMesh(const std::filesystem::path&, const MeshLoadOptions&)> meshLoader;
};

/// Parses and validates a scene file; loads its meshes. Throws InputError for any
/// problem, including values beyond kMaxSceneValue, world-space geometry or lights
/// that can leave +-kMaxSceneExtent at some frame, and fields of view below
/// kMinFovDeg.
Scene loadScene(const std::filesystem::path& path, const SceneLoadOptions& options = {});
/// Same, from text; `path` names the file in messages and anchors relative mesh paths.
Scene parseScene(const std::string& text, const std::filesystem::path& path, const SceneLoadOptions& options = {});

/// Throws InputError when `world` (built from `frameScene`, the scene at `frame`)
/// has a non-finite coordinate or one beyond +-kMaxSceneExtent: the safety net for
/// scenes built in code, which skip the loader's checks. FrameRenderer calls it.
void checkWorldExtent(const Scene& frameScene, const WorldGeometry& world, int frame);


}  // namespace penumbra
