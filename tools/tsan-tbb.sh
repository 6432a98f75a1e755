#!/usr/bin/env bash
# Builds oneTBB's libtbb.so.12 with ThreadSanitizer from Debian's own source package of the installed
# libtbb-dev (same version, same ABI), into build/tsan-tbb/lib, with g++ (the tsan preset's compiler:
# one TSan runtime, GCC's shared libtsan). The tsan preset links its programs with -Wl,-rpath to that
# folder (searched before the system's), so the TSan tests load the instrumented TBB.
#
# Why: Debian's libtbb is not instrumented. Its scheduler hands tasks between threads through its
# own atomics and futex waits, which TSan cannot see, so every handoff — a task object built by one
# thread and run by another, results written in a worker and read after parallel_for returns — is
# reported as a data race (913 reports in test_mixture_fit alone, all inside tbb::detail::d1::start_for
# and friends). Suppressing them would mean suppressing every report with a libtbb frame on either
# stack, i.e. every race in a parallel region: TSan would then check nothing. With the instrumented
# build the same tests report nothing, and a real race in our code is still reported.
#
# Only Debian's source package is used (apt-get source through a private apt state under build/, the
# machine's apt configuration is left alone). Idempotent: does nothing if the library is there.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$PWD/build/tsan-tbb
# The host's package by name and architecture: with arm64 multiarch (tools/cross-aarch64.sh) the bare
# name matches libtbb-dev:arm64 too.
tbb_dev="libtbb-dev:$(dpkg --print-architecture)"
if [ -e "$out/lib/libtbb.so.12" ] && [ "$(cat "$out/lib/VERSION" 2>/dev/null)" = "$(dpkg-query -W -f='${Version}' "$tbb_dev") g++" ]; then
  echo "tsan-tbb: $out/lib/libtbb.so.12 present"
  exit 0
fi
version=$(dpkg-query -W -f='${Version}' "$tbb_dev")
src_pkg=$(dpkg-query -W -f='${source:Package}' "$tbb_dev")
echo "tsan-tbb: building $src_pkg $version with -fsanitize=thread"
work=$out/work
rm -rf "$work"
mkdir -p "$work/lists/partial" "$out/lib"
codename=$(. /etc/os-release && echo "$VERSION_CODENAME")
key=/usr/share/keyrings/debian-archive-keyring.gpg
cat > "$work/sources.list" <<EOF
deb-src [signed-by=$key] http://deb.debian.org/debian $codename main
deb-src [signed-by=$key] http://deb.debian.org/debian $codename-updates main
deb-src [signed-by=$key] http://deb.debian.org/debian-security $codename-security main
EOF
apt_opts=(-o "Dir::Etc::SourceList=$work/sources.list" -o "Dir::Etc::SourceParts=/nonexistent"
          -o "Dir::State::Lists=$work/lists" -o "APT::Sandbox::User=root")
apt-get "${apt_opts[@]}" -qq update
(cd "$work" && apt-get "${apt_opts[@]}" -qq source --download-only "$src_pkg=$version")
dpkg-source --no-check -x "$work"/"${src_pkg}"_*.dsc "$work/src" >/dev/null
# The core library only (no tbbmalloc, tests or examples); TBB_STRICT=OFF because g++ warns that
# TSan does not model atomic_thread_fence (-Wtsan) and oneTBB's strict mode makes warnings errors.
cmake -S "$work/src" -B "$work/build" -G Ninja -DCMAKE_CXX_COMPILER=g++ -DCMAKE_C_COMPILER=gcc \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTBB_SANITIZE=thread -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF \
  -DTBBMALLOC_BUILD=OFF -DTBB_STRICT=OFF -DTBB_CPF=OFF >/dev/null
cmake --build "$work/build" -j "$(nproc)" --target tbb >/dev/null
cp -P "$work"/build/*/libtbb.so* "$out/lib/"
echo "$version g++" > "$out/lib/VERSION"
rm -rf "$work"
echo "tsan-tbb: $out/lib/libtbb.so.12 built"
