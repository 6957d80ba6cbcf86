# Evaluation: accuracy metrics of visibility buffers against a reference.
add_library(penumbra_eval STATIC src/metrics.cpp)
target_include_directories(penumbra_eval PUBLIC include)
target_link_libraries(penumbra_eval PUBLIC penumbra_scenes PRIVATE PkgConfig::OIIO)
