// Memory of a run: how much the machine has, the default limit, and the measured
// peak, for the resource limits of docs/cli.md (`--max-memory`).
//
// A run estimates its peak before it allocates anything large (the frame
// pipeline: render/memory_estimate.h; meshes: scenes/mesh.h) and refuses to start
// when the estimate exceeds its limit, with one line that gives the estimate:
// allocating first and failing with std::bad_alloc (or being killed by the OOM
// killer) half-way through a run is what the limit exists to prevent.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace penumbra {

/// Physical memory available to this process: the machine's RAM, or the cgroup's
/// memory.max (v2) / memory.limit_in_bytes (v1) when that is smaller.
std::uint64_t physicalMemoryBytes();

/// The fraction of physicalMemoryBytes() a run may use by default.
inline constexpr double kDefaultMemoryFraction = 0.75;

/// kDefaultMemoryFraction x physicalMemoryBytes().
std::uint64_t defaultMemoryLimit();

/// Peak resident set size of this process so far (getrusage ru_maxrss), bytes.
std::uint64_t peakResidentBytes();
/// Resident set size of this process now (/proc/self/statm), bytes; 0 if unknown.
std::uint64_t currentResidentBytes();

/// "1.5 GiB", "312 MiB", "12 KiB", "100 B" (binary units, 3 significant digits).
std::string formatBytes(std::uint64_t bytes);

/// Parses "8G", "512M", "1.5GiB", "2000000000", "75%" (of physicalMemoryBytes()).
/// Suffixes K, M, G, T (optionally followed by "iB" or "B") are powers of 1024.
/// std::nullopt when the text is not of that form or the value is 0.
std::optional<std::uint64_t> parseByteSize(const std::string& text);

}  // namespace penumbra
