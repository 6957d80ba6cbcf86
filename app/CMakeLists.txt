# The `penumbra` command line: argument parsing and wording only; the work is in
# the libraries (study/ for render, compare and study).
add_library(penumbra_app STATIC src/cli.cpp)
target_include_directories(penumbra_app PUBLIC include)
target_link_libraries(penumbra_app PUBLIC penumbra_study PRIVATE CLI11::CLI11)

add_executable(penumbra src/main.cpp)
target_link_libraries(penumbra PRIVATE penumbra_app)
