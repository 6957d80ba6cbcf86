# Evaluation: accuracy metrics of visibility buffers against a reference. Depends on
# nothing but core and OpenImageIO: metrics take plain buffers.
file(GLOB _eval_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_eval STATIC ${_eval_sources})
target_include_directories(penumbra_eval PUBLIC include)
target_link_libraries(penumbra_eval PUBLIC penumbra_core PRIVATE PkgConfig::OIIO)
