#pragma once
// Structure-of-arrays quaternion storage: four aligned, contiguous component arrays, so that
// SIMD kernels load whole registers of w, of x, ... without gathers. Views are plain spans,
// which is all a kernel takes.
#include "bmm/kernels/quaternion.hpp"

#include <cstddef>
#include <new>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm {

/// Cache-line (and AVX-512 register) alignment of every SoA array.
inline constexpr std::size_t kSimdAlignment = 64;

namespace detail {
/// Allocations of at least this many bytes are faulted in at once (Linux: madvise
/// MADV_POPULATE_WRITE) rather than page by page on first touch.
inline constexpr std::size_t kPopulateBytes = std::size_t{256} << 10;
/// ::operator new(bytes, alignment), large allocations faulted in at once (kernels/src/memory.cpp).
void* allocate_aligned(std::size_t bytes, std::size_t alignment);
}  // namespace detail

/// std::allocator replacement that aligns to `Alignment` bytes (and faults large buffers in at once).
template <class T, std::size_t Alignment = kSimdAlignment>
struct AlignedAllocator {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = AlignedAllocator<U, Alignment>;
  };
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U, Alignment>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(detail::allocate_aligned(n * sizeof(T), Alignment)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, std::align_val_t{Alignment}); }
  template <class U>
  bool operator==(const AlignedAllocator<U, Alignment>&) const noexcept {
    return true;
  }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

/// Read-only view of n quaternions stored as four component arrays.
template <class T>
struct QuaternionSpan {
  std::span<const T> w, x, y, z;
  std::size_t size() const { return w.size(); }
  QuaternionT<T> operator[](std::size_t i) const { return {w[i], x[i], y[i], z[i]}; }
  QuaternionSpan subspan(std::size_t offset, std::size_t count) const {
    return {w.subspan(offset, count), x.subspan(offset, count), y.subspan(offset, count),
            z.subspan(offset, count)};
  }
};

/// Writable view of n quaternions stored as four component arrays.
template <class T>
struct MutableQuaternionSpan {
  std::span<T> w, x, y, z;
  std::size_t size() const { return w.size(); }
  QuaternionT<T> operator[](std::size_t i) const { return {w[i], x[i], y[i], z[i]}; }
  void set(std::size_t i, const QuaternionT<T>& q) const {
    w[i] = q.w;
    x[i] = q.x;
    y[i] = q.y;
    z[i] = q.z;
  }
  MutableQuaternionSpan subspan(std::size_t offset, std::size_t count) const {
    return {w.subspan(offset, count), x.subspan(offset, count), y.subspan(offset, count),
            z.subspan(offset, count)};
  }
  operator QuaternionSpan<T>() const { return {w, x, y, z}; }
};

/// Owning SoA array of quaternions; reads like an array of records (`a[i]`, `a.set(i, q)`)
/// while storing each component contiguously and 64-byte aligned. Allocate once with
/// `resize`; shrinking and regrowing within the capacity does not allocate.
template <class T>
class QuaternionArray {
 public:
  QuaternionArray() = default;
  explicit QuaternionArray(std::size_t n) { resize(n); }

  std::size_t size() const { return w_.size(); }
  void resize(std::size_t n) {
    w_.resize(n);
    x_.resize(n);
    y_.resize(n);
    z_.resize(n);
  }
  void reserve(std::size_t n) {
    w_.reserve(n);
    x_.reserve(n);
    y_.reserve(n);
    z_.reserve(n);
  }
  QuaternionT<T> operator[](std::size_t i) const { return {w_[i], x_[i], y_[i], z_[i]}; }
  void set(std::size_t i, const QuaternionT<T>& q) {
    w_[i] = q.w;
    x_[i] = q.x;
    y_[i] = q.y;
    z_[i] = q.z;
  }
  void push_back(const QuaternionT<T>& q) {
    w_.push_back(q.w);
    x_.push_back(q.x);
    y_.push_back(q.y);
    z_.push_back(q.z);
  }

  QuaternionSpan<T> view() const { return {w_, x_, y_, z_}; }
  MutableQuaternionSpan<T> mutable_view() { return {w_, x_, y_, z_}; }
  operator QuaternionSpan<T>() const { return view(); }

  std::span<const T> w() const { return w_; }
  std::span<const T> x() const { return x_; }
  std::span<const T> y() const { return y_; }
  std::span<const T> z() const { return z_; }
  std::span<T> w() { return w_; }
  std::span<T> x() { return x_; }
  std::span<T> y() { return y_; }
  std::span<T> z() { return z_; }

 private:
  AlignedVector<T> w_, x_, y_, z_;
};

}  // namespace bmm
