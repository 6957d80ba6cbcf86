add_library(penumbra_rt STATIC src/embree_scene.cpp src/light_samples.cpp src/shadow_rays.cpp)
target_include_directories(penumbra_rt PUBLIC include)
target_link_libraries(penumbra_rt PUBLIC penumbra_scenes glm::glm TBB::tbb PRIVATE embree)
