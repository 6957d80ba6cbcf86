add_library(penumbra_scenes STATIC
  src/error.cpp src/mesh.cpp src/primitives.cpp src/scene.cpp src/scene_io.cpp src/builtin.cpp)
target_include_directories(penumbra_scenes PUBLIC include)
target_link_libraries(penumbra_scenes PUBLIC glm::glm PRIVATE assimp::assimp nlohmann_json::nlohmann_json)
target_compile_definitions(penumbra_scenes PRIVATE
  PENUMBRA_SCENE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PENUMBRA_MESH_DIR="${PENUMBRA_MESH_DIR}")
