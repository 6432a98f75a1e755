#pragma once
// Private to quaternion_batch.cpp and quaternion_batch_simd.cpp: the explicit instantiations of the batch quaternion kernels
// (float and double), in the public functions' namespace and in each SIMD target's.
#define BMM_INSTANTIATE_QUATERNION_BATCH(T)                                                       \
  template void multiply<T>(QuaternionInput<T>, QuaternionInput<T>, MutableQuaternionSpan<T>);    \
  template void multiply<T>(const QuaternionT<T>&, QuaternionInput<T>, MutableQuaternionSpan<T>); \
  template void multiply<T>(QuaternionInput<T>, const QuaternionT<T>&, MutableQuaternionSpan<T>); \
  template void conjugate<T>(QuaternionInput<T>, MutableQuaternionSpan<T>);                       \
  template void normalize<T>(QuaternionInput<T>, MutableQuaternionSpan<T>);                       \
  template void compose_normalized<T>(QuaternionInput<T>, const QuaternionT<T>&, QuaternionInput<T>,        \
                                      MutableQuaternionSpan<T>);                                            \
  template void rotate<T>(QuaternionInput<T>, ComponentInput<T>, ComponentInput<T>,               \
                          ComponentInput<T>, std::span<T>, ComponentOutput<T>,                    \
                          ComponentOutput<T>);                                                    \
  template void rotate<T>(QuaternionInput<T>, const Eigen::Matrix<T, 3, 1>&, ComponentOutput<T>,  \
                          ComponentOutput<T>, ComponentOutput<T>);                                \
  template bool from_rows<T>(const T*, MutableQuaternionSpan<T>);                                 \
  template void to_rows<T>(QuaternionInput<T>, T*);                                               \
  template void angular_distance_deg<T>(QuaternionInput<T>, QuaternionInput<T>, std::span<T>);    \
  template void angular_distance_deg<T>(const QuaternionT<T>&, QuaternionInput<T>,                \
                                        std::type_identity_t<std::span<T>>);
