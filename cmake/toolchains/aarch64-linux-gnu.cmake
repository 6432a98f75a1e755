# Cross-compiling bmm for aarch64 Linux on a Debian x86-64 host (tools/cross-aarch64.sh):
# Debian's g++-aarch64-linux-gnu, the arm64 multiarch -dev packages (dpkg --add-architecture arm64)
# and qemu-user-static to run what was built (CTest runs each test program through it).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# The arm64 packages are found by their multiarch directories (lib/aarch64-linux-gnu).
set(PKG_CONFIG_EXECUTABLE aarch64-linux-gnu-pkg-config CACHE FILEPATH "pkg-config of the arm64 packages")
set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-aarch64-static)  # arm64 libc from multiarch (libc6:arm64)
