#pragma once
// Single-producer / single-consumer "latest value" channel (a triple buffer): the physics thread publishes a
// snapshot each frame and the haptic thread reads the newest one, neither ever blocking or waiting for the other.
// The writer owns one slot, the reader another, and the third is handed over by an atomic exchange, so no slot is
// ever accessed by both threads at once (free of data races under the C++ memory model, not just in practice).
#include <array>
#include <atomic>
#include <cstdint>

namespace eti::interaction {
template <class T>
class LatestValue {
 public:
  explicit LatestValue(const T& initial = T{}) { slots_.fill(initial); }

  /// Producer thread only.
  void publish(const T& value) {
    slots_[back_] = value;
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | fresh_bit), std::memory_order_acq_rel);
    back_ = previous & index_mask;
  }

  /// Consumer thread only: the newest published value (or the initial one before any publish). Wait-free.
  const T& read() {
    if (middle_.load(std::memory_order_relaxed) & fresh_bit) {
      const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = previous & index_mask;
    }
    return slots_[front_];
  }

 private:
  static constexpr std::uint8_t fresh_bit = 4;
  static constexpr std::uint8_t index_mask = 3;
  std::array<T, 3> slots_;
  std::uint8_t back_ = 0;                // producer's slot
  std::atomic<std::uint8_t> middle_{1};  // the slot in transit, plus whether it is newer than the reader's
  std::uint8_t front_ = 2;               // consumer's slot
};
}  // namespace eti::interaction
