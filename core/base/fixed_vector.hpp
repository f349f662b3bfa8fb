// FixedVector<T>: a vector whose capacity is chosen once, at start-up, and never grows.
//
// The storage is allocated by the constructor (or by allocate(), for members that are sized after
// construction) and never again: try_push_back() returns false when full instead of reallocating,
// so a stage that owns FixedVectors allocates nothing in its steady state. Not thread-safe.
#pragma once

#include <cassert>
#include <cstddef>
#include <memory>
#include <new>
#include <span>
#include <type_traits>
#include <utility>

namespace sylva {

template <typename T>
class FixedVector {
 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;

  FixedVector() = default;
  /// Allocates room for `capacity` elements, once.
  explicit FixedVector(std::size_t capacity) { allocate(capacity); }

  FixedVector(const FixedVector&) = delete;
  FixedVector& operator=(const FixedVector&) = delete;
  FixedVector(FixedVector&& other) noexcept { swap(other); }
  FixedVector& operator=(FixedVector&& other) noexcept {
    if (this != &other) {
      release();
      swap(other);
    }
    return *this;
  }
  ~FixedVector() { release(); }

  /// Replaces the storage by one of `capacity` elements. Start-up only: this allocates.
  void allocate(std::size_t capacity) {
    release();
    if (capacity == 0) return;
    data_ = std::allocator<T>{}.allocate(capacity);
    capacity_ = capacity;
  }

  /// Appends a copy of `value`; false (and nothing changes) when the vector is full.
  [[nodiscard]] bool try_push_back(const T& value) noexcept(
      std::is_nothrow_copy_constructible_v<T>) {
    if (size_ == capacity_) return false;
    std::construct_at(data_ + size_, value);
    ++size_;
    return true;
  }
  [[nodiscard]] bool try_push_back(T&& value) noexcept(std::is_nothrow_move_constructible_v<T>) {
    if (size_ == capacity_) return false;
    std::construct_at(data_ + size_, std::move(value));
    ++size_;
    return true;
  }
  /// Constructs in place; nullptr when full.
  template <typename... Args>
  [[nodiscard]] T* try_emplace_back(Args&&... args) {
    if (size_ == capacity_) return nullptr;
    T* slot = std::construct_at(data_ + size_, std::forward<Args>(args)...);
    ++size_;
    return slot;
  }

  void pop_back() noexcept {
    assert(size_ > 0);
    --size_;
    std::destroy_at(data_ + size_);
  }
  /// Destroys every element; keeps the storage.
  void clear() noexcept {
    std::destroy(data_, data_ + size_);
    size_ = 0;
  }
  /// Shrinks to `count` elements (count <= size()).
  void truncate(std::size_t count) noexcept {
    assert(count <= size_);
    std::destroy(data_ + count, data_ + size_);
    size_ = count;
  }
  /// Grows to `count` default-constructed elements; false when count > capacity().
  [[nodiscard]] bool try_resize(std::size_t count) {
    if (count > capacity_) return false;
    if (count < size_) {
      truncate(count);
      return true;
    }
    for (std::size_t i = size_; i < count; ++i) std::construct_at(data_ + i);
    size_ = count;
    return true;
  }

  /// Grows to `count` elements without writing the new ones, for scratch that is always written
  /// before it is read: the pages become resident only as far as the work reaches, where
  /// try_resize (or std::vector::assign) would touch the whole capacity at start-up. For
  /// trivially copyable, trivially destructible (implicit-lifetime) element types only; false
  /// when count > capacity().
  [[nodiscard]] bool try_resize_for_overwrite(std::size_t count) noexcept
      requires(std::is_trivially_copyable_v<T>&& std::is_trivially_destructible_v<T>) {
    if (count > capacity_) return false;
    size_ = count;
    return true;
  }

  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] bool full() const noexcept { return size_ == capacity_; }

  T& operator[](std::size_t i) noexcept {
    assert(i < size_);
    return data_[i];
  }
  const T& operator[](std::size_t i) const noexcept {
    assert(i < size_);
    return data_[i];
  }
  T& back() noexcept { return (*this)[size_ - 1]; }
  const T& back() const noexcept { return (*this)[size_ - 1]; }
  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }
  iterator begin() noexcept { return data_; }
  iterator end() noexcept { return data_ + size_; }
  const_iterator begin() const noexcept { return data_; }
  const_iterator end() const noexcept { return data_ + size_; }

  std::span<T> span() noexcept { return {data_, size_}; }
  std::span<const T> span() const noexcept { return {data_, size_}; }

  /// Bytes of storage held (for memory-budget accounting).
  [[nodiscard]] std::size_t storage_bytes() const noexcept { return capacity_ * sizeof(T); }

  /// Exchanges storage, size and capacity with `other` (hands a filled buffer over; no
  /// allocation, no copy).
  void swap(FixedVector& other) noexcept {
    std::swap(data_, other.data_);
    std::swap(size_, other.size_);
    std::swap(capacity_, other.capacity_);
  }

 private:
  void release() noexcept {
    clear();
    if (data_ != nullptr) std::allocator<T>{}.deallocate(data_, capacity_);
    data_ = nullptr;
    capacity_ = 0;
  }

  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace sylva
