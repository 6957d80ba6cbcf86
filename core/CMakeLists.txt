# Cross-cutting services every library uses: errors, the parallel facility (the
# only code that includes TBB), random numbers, hashing, timers, counters,
# progress, and light sampling with the horizon rule.
file(GLOB _core_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_core STATIC ${_core_sources})
target_include_directories(penumbra_core PUBLIC include)
target_link_libraries(penumbra_core PUBLIC glm::glm PRIVATE TBB::tbb)
