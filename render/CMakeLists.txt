# The frame pipeline (the only owner of the rasterizer, the thread pool and the
# timing) and shading.
file(GLOB _render_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_render STATIC ${_render_sources})
target_include_directories(penumbra_render PUBLIC include)
target_link_libraries(penumbra_render PUBLIC penumbra_shadows penumbra_raster penumbra_scenes penumbra_core)
