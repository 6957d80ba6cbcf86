// The only translation unit that includes TBB (see parallel.h).
#include "penumbra/core/parallel.h"

#include "penumbra/core/interrupt.h"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace penumbra {

struct ThreadPool::Impl {
  explicit Impl(int n) : arena(n) {
    // An arena larger than the machine needs TBB's global worker limit raised, or
    // TBB caps it (and warns on stderr). Where several such limits are alive TBB
    // applies the smallest; threads() reports what is in effect.
    if (n > tbb::info::default_concurrency())
      limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    static_cast<std::size_t>(n));
  }
  std::unique_ptr<tbb::global_control> limit;
  tbb::task_arena arena;
};

ThreadPool::ThreadPool(int threads) {
  PENUMBRA_CHECK(threads >= 0, "threads=", threads);
  impl_ = std::make_unique<Impl>(threads > 0 ? threads : hardwareThreads());
}
ThreadPool::~ThreadPool() = default;

void ThreadPool::execute(const std::function<void()>& fn) { impl_->arena.execute(fn); }

int ThreadPool::threads() const {
  const auto allowed = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(impl_->arena.max_concurrency()), allowed));
}

int ThreadPool::hardwareThreads() { return tbb::info::default_concurrency(); }

int currentConcurrency() { return tbb::this_task_arena::max_concurrency(); }

int currentThreadSlot() {
  const int s = tbb::this_task_arena::current_thread_index();
  return s == tbb::task_arena::not_initialized ? 0 : s;
}

void parallelForRange(std::size_t begin, std::size_t end, std::size_t grain,
                      const std::function<void(std::size_t, std::size_t)>& body) {
  if (begin >= end) return;
  checkInterrupt();
  // Every task is a safe point (core/interrupt.h): TBB cancels the loop and
  // rethrows Interrupted in the caller.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end, std::max<std::size_t>(grain, 1)),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      checkInterrupt();
                      body(r.begin(), r.end());
                    });
}

}  // namespace penumbra
