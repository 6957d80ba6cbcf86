# Embree 3 ray queries and the shadow-ray kernel.
file(GLOB _rt_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_rt STATIC ${_rt_sources})
target_include_directories(penumbra_rt PUBLIC include)
target_link_libraries(penumbra_rt PUBLIC penumbra_scenes penumbra_core glm::glm PRIVATE embree)
