// The `penumbra` command line. runCli returns the process exit code:
//   0 success, 2 bad input (scene, mesh, option; one line on stderr), 1 internal error.
#pragma once

namespace penumbra {
int runCli(int argc, char** argv);
}
