# Shadow algorithms: the interface, the registry, one source file per algorithm,
# and their shared kernels. New files in src/ are picked up without editing this
# file (docs/adding-an-algorithm.md).
file(GLOB _shadows_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_shadows STATIC ${_shadows_sources})
target_include_directories(penumbra_shadows PUBLIC include)
target_link_libraries(penumbra_shadows PUBLIC penumbra_raster penumbra_rt penumbra_scenes penumbra_core
                      nlohmann_json::nlohmann_json PRIVATE Boost::headers)
# Boost 1.74's headers include deprecated Boost headers of their own; silence the notes.
target_compile_definitions(penumbra_shadows PRIVATE BOOST_ALLOW_DEPRECATED_HEADERS)
