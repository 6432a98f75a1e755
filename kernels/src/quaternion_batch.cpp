// The batch quaternion kernels forwarded to the SIMD target chosen at run time
// (quaternion_batch_simd.cpp).
#include "bmm/kernels/quaternion_batch.hpp"

#include "quaternion_batch_instances.hpp"

#include "simd_dispatch.hpp"

#define BMM_QUATERNION_BATCH_DECLARATIONS                                                                    \
  template <class T>                                                                                         \
  void multiply(QuaternionInput<T>, QuaternionInput<T>, MutableQuaternionSpan<T>);                           \
  template <class T>                                                                                         \
  void multiply(const QuaternionT<T>&, QuaternionInput<T>, MutableQuaternionSpan<T>);                        \
  template <class T>                                                                                         \
  void multiply(QuaternionInput<T>, const QuaternionT<T>&, MutableQuaternionSpan<T>);                        \
  template <class T>                                                                                         \
  void compose_normalized(QuaternionInput<T>, const QuaternionT<T>&, QuaternionInput<T>,                     \
                          MutableQuaternionSpan<T>);                                                         \
  template <class T>                                                                                         \
  void conjugate(QuaternionInput<T>, MutableQuaternionSpan<T>);                                              \
  template <class T>                                                                                         \
  void normalize(QuaternionInput<T>, MutableQuaternionSpan<T>);                                              \
  template <class T>                                                                                         \
  void rotate(QuaternionInput<T>, ComponentInput<T>, ComponentInput<T>, ComponentInput<T>, std::span<T>,     \
              ComponentOutput<T>, ComponentOutput<T>);                                                       \
  template <class T>                                                                                         \
  void rotate(QuaternionInput<T>, const Eigen::Matrix<T, 3, 1>&, ComponentOutput<T>, ComponentOutput<T>,     \
              ComponentOutput<T>);                                                                           \
  template <class T>                                                                                         \
  void angular_distance_deg(QuaternionInput<T>, QuaternionInput<T>, std::span<T>);                           \
  template <class T>                                                                                         \
  void angular_distance_deg(const QuaternionT<T>&, QuaternionInput<T>, std::type_identity_t<std::span<T>>);  \
  template <class T>                                                                                         \
  bool from_rows(const T*, MutableQuaternionSpan<T>);                                                        \
  template <class T>                                                                                         \
  void to_rows(QuaternionInput<T>, T*);

BMM_SIMD_DECLARE(BMM_QUATERNION_BATCH_DECLARATIONS)
#undef BMM_QUATERNION_BATCH_DECLARATIONS

namespace bmm {

template <class T>
void multiply(QuaternionInput<T> a, QuaternionInput<T> b, MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(multiply<T>(a, b, out))
}
template <class T>
void multiply(const QuaternionT<T>& a, QuaternionInput<T> b, MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(multiply<T>(a, b, out))
}
template <class T>
void multiply(QuaternionInput<T> a, const QuaternionT<T>& b, MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(multiply<T>(a, b, out))
}
template <class T>
void compose_normalized(QuaternionInput<T> a, const QuaternionT<T>& t, QuaternionInput<T> b,
                        MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(compose_normalized<T>(a, t, b, out))
}
template <class T>
void conjugate(QuaternionInput<T> in, MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(conjugate<T>(in, out))
}
template <class T>
void normalize(QuaternionInput<T> in, MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(normalize<T>(in, out))
}
template <class T>
void rotate(QuaternionInput<T> q, ComponentInput<T> vx, ComponentInput<T> vy, ComponentInput<T> vz,
            std::span<T> out_x, ComponentOutput<T> out_y, ComponentOutput<T> out_z) {
  BMM_SIMD_DISPATCH(rotate<T>(q, vx, vy, vz, out_x, out_y, out_z))
}
template <class T>
void rotate(QuaternionInput<T> q, const Eigen::Matrix<T, 3, 1>& v, ComponentOutput<T> out_x,
            ComponentOutput<T> out_y, ComponentOutput<T> out_z) {
  BMM_SIMD_DISPATCH(rotate<T>(q, v, out_x, out_y, out_z))
}
template <class T>
void angular_distance_deg(QuaternionInput<T> a, QuaternionInput<T> b, std::span<T> out) {
  BMM_SIMD_DISPATCH(angular_distance_deg<T>(a, b, out))
}
template <class T>
void angular_distance_deg(const QuaternionT<T>& ref, QuaternionInput<T> b, std::type_identity_t<std::span<T>> out) {
  BMM_SIMD_DISPATCH(angular_distance_deg<T>(ref, b, out))
}
template <class T>
bool from_rows(const T* rows, MutableQuaternionSpan<T> out) {
  BMM_SIMD_DISPATCH(from_rows<T>(rows, out))
}
template <class T>
void to_rows(QuaternionInput<T> q, T* rows) {
  BMM_SIMD_DISPATCH(to_rows<T>(q, rows))
}

BMM_INSTANTIATE_QUATERNION_BATCH(float)
BMM_INSTANTIATE_QUATERNION_BATCH(double)

}  // namespace bmm
