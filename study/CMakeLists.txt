# The experiment layer: study files, grid expansion and cell keys, the one run
# function, the cell store, the study runner, results, the report, and the output
# writers `render` and `compare` use.
file(GLOB _study_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(penumbra_study STATIC ${_study_sources})
target_include_directories(penumbra_study PUBLIC include)
target_link_libraries(penumbra_study PUBLIC penumbra_render penumbra_shadows penumbra_eval penumbra_rt penumbra_scenes
                      penumbra_core nlohmann_json::nlohmann_json PkgConfig::OIIO ZLIB::ZLIB)
target_compile_definitions(penumbra_study PRIVATE
  PENUMBRA_STUDY_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PENUMBRA_REPORT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/report/make_report.py")
