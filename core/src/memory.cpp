#include "penumbra/core/memory.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

namespace penumbra {

namespace {

std::optional<std::uint64_t> readLimitFile(const char* path) {
  std::ifstream f(path);
  std::string s;
  if (!(f >> s) || s == "max") return std::nullopt;
  try {
    std::size_t used = 0;
    const unsigned long long v = std::stoull(s, &used);
    if (used != s.size() || v == 0) return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace

std::uint64_t physicalMemoryBytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  std::uint64_t ram = pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page)
                                            : std::uint64_t(8) << 30;
  for (const char* p : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"})
    if (const auto v = readLimitFile(p); v && *v < ram) ram = *v;
  return ram;
}

std::uint64_t defaultMemoryLimit() {
  return static_cast<std::uint64_t>(kDefaultMemoryFraction * static_cast<double>(physicalMemoryBytes()));
}

std::uint64_t peakResidentBytes() {
  rusage r{};
  ::getrusage(RUSAGE_SELF, &r);
  return static_cast<std::uint64_t>(r.ru_maxrss) * 1024u;  // Linux reports KiB
}

std::uint64_t currentResidentBytes() {
  std::ifstream f("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  if (!(f >> size >> resident)) return 0;
  return resident * static_cast<std::uint64_t>(::sysconf(_SC_PAGE_SIZE));
}

std::string formatBytes(std::uint64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1024.0 && u < 5) {
    v /= 1024.0;
    ++u;
  }
  char buf[32];
  if (u == 0) std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(bytes));
  else std::snprintf(buf, sizeof buf, v < 10.0 ? "%.2f %s" : v < 100.0 ? "%.1f %s" : "%.0f %s", v, units[u]);
  return buf;
}

std::optional<std::uint64_t> parseByteSize(const std::string& text) {
  std::size_t i = 0;
  while (i < text.size() && (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '.')) ++i;
  if (i == 0) return std::nullopt;
  double v = 0.0;
  try {
    std::size_t used = 0;
    v = std::stod(text.substr(0, i), &used);
    if (used != i) return std::nullopt;
  } catch (const std::exception&) {
    return std::nullopt;
  }
  std::string unit = text.substr(i);
  for (char& c : unit) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  double scale = 1.0;
  if (unit == "%") {
    if (v > 100.0) return std::nullopt;
    scale = static_cast<double>(physicalMemoryBytes()) / 100.0;
  } else if (!unit.empty()) {
    const std::string units = "KMGT";
    const auto k = units.find(unit[0]);
    if (k == std::string::npos) {
      if (unit != "B") return std::nullopt;
    } else {
      const std::string rest = unit.substr(1);
      if (!rest.empty() && rest != "B" && rest != "IB") return std::nullopt;
      scale = std::pow(1024.0, static_cast<double>(k + 1));
    }
  }
  const double bytes = v * scale;
  if (!(bytes >= 1.0) || bytes > 1.8e19) return std::nullopt;
  return static_cast<std::uint64_t>(bytes);
}

}  // namespace penumbra
