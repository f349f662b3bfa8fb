// Resident memory of a block of storage, from the kernel (mincore): the probe that turns the
// stages' buffer_bytes() into a report of what is resident (core/base/buffer_bytes.hpp).
//
// Pages become resident when first written and stay so (nothing here releases them), so at the
// end of a mission a buffer's resident bytes are its high-water mark. Whole pages are counted: a
// page shared by two small blocks counts for both, which matters only for blocks of a few pages.
#pragma once

#include <cstdint>

namespace sylva::rt {

/// Bytes of the pages spanning [data, data + bytes) that are resident; all of them when mincore
/// fails (not known to be fewer: the report errs towards more). Never allocates (a StorageProbe).
[[nodiscard]] std::uint64_t resident_bytes(const void* data, std::uint64_t bytes) noexcept;

}  // namespace sylva::rt
