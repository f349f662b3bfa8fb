// buffer_bytes(): the bytes a container's storage holds (its capacity, not its size), so that a
// stage can report what configure() sized for the memory budget (rt/memory_budget.hpp).
//
// The same accounting also answers "how much of it is resident": under a ScopedStorageProbe
// every buffer_bytes() (and storage_bytes_at()) on that thread reports what the probe says of the
// storage instead of its size. The probe is the caller's (rt/resident_memory.hpp asks the kernel
// with mincore()); the core itself makes no system call. Each stage's buffer_bytes() thereby
// doubles as its resident-memory report without a second list of its buffers.
#pragma once

#include <cstdint>

namespace sylva {

/// Reports on `bytes` of storage at `data`; must not allocate or throw.
using StorageProbe = std::uint64_t (*)(const void* data, std::uint64_t bytes) noexcept;

namespace detail {
inline thread_local StorageProbe storage_probe = nullptr;
}  // namespace detail

/// Installs `probe` for the calling thread while it lives (nesting restores the outer one).
class ScopedStorageProbe {
 public:
  explicit ScopedStorageProbe(StorageProbe probe) noexcept : previous_(detail::storage_probe) {
    detail::storage_probe = probe;
  }
  ~ScopedStorageProbe() { detail::storage_probe = previous_; }
  ScopedStorageProbe(const ScopedStorageProbe&) = delete;
  ScopedStorageProbe& operator=(const ScopedStorageProbe&) = delete;

 private:
  StorageProbe previous_;
};

/// `bytes` of storage at `data`: its size, or the probe's answer under a ScopedStorageProbe.
[[nodiscard]] inline std::uint64_t storage_bytes_at(const void* data,
                                                    std::uint64_t bytes) noexcept {
  const StorageProbe probe = detail::storage_probe;
  return probe != nullptr && data != nullptr && bytes > 0 ? probe(data, bytes) : bytes;
}

/// capacity() x sizeof(value_type): std::vector, FixedVector and anything shaped like them
/// (probed when it has data(); std::vector<bool> has none and reports its size).
template <typename Container>
[[nodiscard]] std::uint64_t buffer_bytes(const Container& c) noexcept {
  const auto bytes =
      static_cast<std::uint64_t>(c.capacity()) * sizeof(typename Container::value_type);
  if constexpr (requires { c.data(); }) {
    return storage_bytes_at(static_cast<const void*>(c.data()), bytes);
  } else {
    return bytes;
  }
}

/// The sum over several containers.
template <typename... Containers>
[[nodiscard]] std::uint64_t buffer_bytes_of(const Containers&... c) noexcept {
  return (buffer_bytes(c) + ... + 0);
}

}  // namespace sylva
