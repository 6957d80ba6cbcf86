# Scene description: the scene format, mesh loading (assimp), primitives, animation.
file(GLOB _scenes_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_scenes STATIC ${_scenes_sources})
target_include_directories(penumbra_scenes PUBLIC include)
target_link_libraries(penumbra_scenes PUBLIC penumbra_core glm::glm PRIVATE assimp::assimp nlohmann_json::nlohmann_json)
target_compile_definitions(penumbra_scenes PRIVATE
  PENUMBRA_SCENE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PENUMBRA_MESH_DIR="${PENUMBRA_MESH_DIR}")
