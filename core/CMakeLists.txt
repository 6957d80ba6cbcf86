# Cross-cutting services every library uses: errors, the parallel facility (the
# only code that includes TBB), random numbers, hashing, timers, counters,
# progress, strict JSON reading, the build identity, and light sampling with the
# horizon rule.
configure_file(src/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp @ONLY)
file(GLOB _core_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_core STATIC ${_core_sources} ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
target_include_directories(penumbra_core PUBLIC include)
target_link_libraries(penumbra_core PUBLIC glm::glm nlohmann_json::nlohmann_json PRIVATE TBB::tbb)
