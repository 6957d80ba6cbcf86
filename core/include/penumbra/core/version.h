// Build identity: the project version and `git describe --always --dirty` at
// configure time ("unknown" outside a git checkout). Recorded in stats.json and
// part of every study cell's key, so a rebuilt program never reuses stale cells.
#pragma once

namespace penumbra {

const char* penumbraVersion();
const char* gitRevision();

}  // namespace penumbra
