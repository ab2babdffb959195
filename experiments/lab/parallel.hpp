// Work split over threads: fn(i) for i in [0, count), by `jobs` threads taking
// indices from one counter. The first exception thrown by fn is rethrown
// after every thread has stopped. Only for thread-safe work (the Newton
// backends; Ipopt's MUMPS is not thread-safe).
#pragma once

#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace ppcm::experiments {

template <class Fn>
void parallel_for(int jobs, long count, Fn&& fn) {
  std::atomic<long> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    for (long i = next++; i < count; i = next++) {
      try {
        fn(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = count;
      }
    }
  };
  const int threads = jobs < 1 ? 1 : jobs;
  if (threads == 1 || count <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (std::thread& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace ppcm::experiments
