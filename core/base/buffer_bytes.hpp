// buffer_bytes(): the bytes a container's storage holds (its capacity, not its size), so that a
// stage can report what configure() sized for the memory budget (rt/memory_budget.hpp).
#pragma once

#include <cstdint>

namespace sylva {

/// capacity() x sizeof(value_type): std::vector, FixedVector and anything shaped like them.
template <typename Container>
[[nodiscard]] std::uint64_t buffer_bytes(const Container& c) noexcept {
  return static_cast<std::uint64_t>(c.capacity()) * sizeof(typename Container::value_type);
}

/// The sum over several containers.
template <typename... Containers>
[[nodiscard]] std::uint64_t buffer_bytes_of(const Containers&... c) noexcept {
  return (buffer_bytes(c) + ... + 0);
}

}  // namespace sylva
