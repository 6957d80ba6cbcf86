# Writes core's version.cpp with the current `git describe` (run at every build by the
# penumbra_version target, so a binary never reports the revision it was configured
# at). The file is replaced only when its text changes, so an unchanged revision
# rebuilds nothing.
#
#   cmake -DSOURCE_DIR=... -DGIT_EXECUTABLE=... -DPROJECT_VERSION=... -DIN=... -DOUT=... -P git_revision.cmake
set(PENUMBRA_GIT_REVISION "unknown")
if(GIT_EXECUTABLE AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" describe --always --dirty --abbrev=12
                  WORKING_DIRECTORY "${SOURCE_DIR}" OUTPUT_VARIABLE PENUMBRA_GIT_REVISION
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT PENUMBRA_GIT_REVISION)
    set(PENUMBRA_GIT_REVISION "unknown")
  endif()
endif()
configure_file("${IN}" "${OUT}.tmp" @ONLY)
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.tmp")
