# Cross-cutting services every library uses: errors, the parallel facility (the
# only code that includes TBB), random numbers, hashing, timers, counters,
# progress, strict JSON reading, the build identity, and light sampling with the
# horizon rule.
set(_version_cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
# Regenerated at every build (the file changes only when the revision does), so a
# binary reports the revision it was built from, not the one it was configured at.
add_custom_target(penumbra_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DGIT_EXECUTABLE=${GIT_EXECUTABLE}
          -DPROJECT_VERSION=${PROJECT_VERSION} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/src/version.cpp.in
          -DOUT=${_version_cpp} -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${_version_cpp}
  COMMENT "git revision for version.cpp" VERBATIM)
file(GLOB _core_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_core STATIC ${_core_sources} ${_version_cpp})
add_dependencies(penumbra_core penumbra_version)
target_include_directories(penumbra_core PUBLIC include)
target_link_libraries(penumbra_core PUBLIC glm::glm nlohmann_json::nlohmann_json PRIVATE TBB::tbb)
