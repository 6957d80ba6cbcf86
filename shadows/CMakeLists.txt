add_library(penumbra_shadows STATIC
  src/params.cpp src/algorithm.cpp src/progress.cpp src/hard.cpp src/reference.cpp src/analytic.cpp
  src/filtering.cpp src/pcf.cpp src/pcss.cpp src/moments.cpp src/afsm.cpp src/bitmask.cpp src/sample_tests.cpp
  src/shading.cpp src/frame_renderer.cpp)
target_include_directories(penumbra_shadows PUBLIC include)
target_link_libraries(penumbra_shadows PUBLIC penumbra_raster penumbra_rt penumbra_scenes TBB::tbb)
