#include "penumbra/core/interrupt.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstring>

namespace penumbra {

namespace {

std::atomic<int> g_signal{0};
std::atomic<bool> g_installed{false};

constexpr int kSlots = 64;
constexpr std::size_t kPathBytes = 4096;
struct Slot {
  std::atomic<int> state{0};  // 0 free, 1 being filled, 2 registered
  char path[kPathBytes];
};
Slot g_slots[kSlots];
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");

extern "C" void penumbraOnSignal(int sig) {
  int expected = 0;
  if (g_signal.compare_exchange_strong(expected, sig)) return;  // first signal: stop at the next safe point
  // Second signal: quit now. unlink, signal and raise are async-signal-safe.
  for (Slot& s : g_slots)
    if (s.state.load(std::memory_order_acquire) == 2) ::unlink(s.path);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

const char* signalName(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    default: return nullptr;
  }
}

}  // namespace

Interrupted::Interrupted(int sig) : signal_(sig) {
  const char* name = signalName(sig);
  message_ = std::string("interrupted by ") + (name ? name : "signal " + std::to_string(sig));
}

void installInterruptHandlers() {
  if (g_installed.exchange(true)) return;
  struct sigaction sa {};
  sa.sa_handler = penumbraOnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // libraries that do not retry EINTR keep working
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

int pendingInterrupt() noexcept { return g_signal.load(std::memory_order_relaxed); }

void checkInterrupt() {
  if (const int s = pendingInterrupt()) throw Interrupted(s);
}

void requestInterrupt(int sig) noexcept {
  int expected = 0;
  g_signal.compare_exchange_strong(expected, sig);
}

void clearInterrupt() noexcept { g_signal.store(0); }

TemporaryRegistration::TemporaryRegistration(const std::filesystem::path& path) noexcept {
  const std::string& s = path.native();
  if (s.size() >= kPathBytes) return;
  for (int i = 0; i < kSlots; ++i) {
    int expected = 0;
    if (!g_slots[i].state.compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) continue;
    std::memcpy(g_slots[i].path, s.c_str(), s.size() + 1);
    g_slots[i].state.store(2, std::memory_order_release);
    slot_ = i;
    return;
  }
}

TemporaryRegistration::~TemporaryRegistration() {
  if (slot_ >= 0) g_slots[slot_].state.store(0, std::memory_order_release);
}

}  // namespace penumbra
