# Views, the tiled rasterizer, view samples (G-buffer) and light-space maps.
file(GLOB _raster_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_raster STATIC ${_raster_sources})
target_include_directories(penumbra_raster PUBLIC include)
target_link_libraries(penumbra_raster PUBLIC penumbra_scenes penumbra_core glm::glm)
