add_library(penumbra_raster STATIC src/view.cpp src/rasterizer.cpp src/view_samples.cpp src/light_map.cpp)
target_include_directories(penumbra_raster PUBLIC include)
target_link_libraries(penumbra_raster PUBLIC penumbra_scenes glm::glm TBB::tbb)
