configure_file(src/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.h @ONLY)

add_library(penumbra_app STATIC src/cli.cpp src/outputs.cpp src/compare.cpp src/figures.cpp)
target_include_directories(penumbra_app PUBLIC include PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(penumbra_app PUBLIC penumbra_render penumbra_shadows penumbra_eval nlohmann_json::nlohmann_json PkgConfig::OIIO
                      PRIVATE CLI11::CLI11)

add_executable(penumbra src/main.cpp)
target_link_libraries(penumbra PRIVATE penumbra_app)
