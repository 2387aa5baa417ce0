#!/usr/bin/env bash
# The README's two commands.
#   host_tools/bootstrap.sh catch   install what is missing, build, run one simulated catch (+ plot)
#   host_tools/bootstrap.sh test    install what is missing, build, run the whole test suite
#                                   (Release suite, then the AddressSanitizer+UBSan suite)
# Idempotent: packages already present are not touched; builds are incremental.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
jobs=$(nproc 2>/dev/null || echo 2)

log() { printf '\n== %s\n' "$*"; }

read_packages() { sed -e 's/#.*//' -e '/^[[:space:]]*$/d' "$@" | awk '{print $1}'; }

install_missing() {
  local missing=()
  for p in $(read_packages "$@"); do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    log "all Debian packages present"
    return
  fi
  log "installing missing Debian packages: ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" > /dev/null
}

configure() {  # configure <dir> <build-type> [cmake args...]
  local dir=$1 type=$2; shift 2
  cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE="$type" "$@" > "$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log"; return 1; }
}

timed() {  # timed <label> <command...>
  local label=$1; shift
  local t0=$SECONDS
  "$@"
  printf '   [%s: %d s]\n' "$label" $((SECONDS - t0))
}

case "${1:-}" in
  catch)
    start=$SECONDS
    timed packages install_missing host_tools/setup/packages-build.txt
    mkdir -p build
    log "building the retro tool (Release)"
    # Only what the main job runs is configured: no tests, benchmarks or header check, so none of the
    # test-only packages is needed. The test command below turns them on in the same tree.
    configure build/release Release -DRETRO_BUILD_TESTS=OFF -DRETRO_BUILD_BENCHMARKS=OFF -DRETRO_HEADER_CHECK=OFF
    timed build cmake --build build/release --target retro -j "$jobs"
    mkdir -p out
    log "running the main job: one simulated catch"
    timed run build/release/host_tools/retro sim --plot out/catch.png --trace out/catch.csv
    log "main job done in $((SECONDS - start)) s"
    cat <<'NEXT'
Next, try (docs/tools.md has every command and option):
  build/release/host_tools/retro sim --method warm_start_mpc --regret    another method, against the oracle
  build/release/host_tools/retro sweep --throws 50 -j 2 -o out/sweep.csv  every method on 50 random throws
  build/release/host_tools/retro plot out/sweep.csv -o out/sweep.png      the sweep as a figure
  build/release/host_tools/retro replay out/catch.csv                     re-run the traced catch, tick for tick
  bash host_tools/bootstrap.sh test                                       the whole test suite
NEXT
    ;;
  test)
    start=$SECONDS
    timed packages install_missing host_tools/setup/packages-build.txt host_tools/setup/packages-test.txt
    mkdir -p build
    log "Release build"
    # Benchmarks are run by hand (docs/peers.md) and never by ctest, so this tree does not build
    # them (their build is a large share of the CPU time); a tree configured without this flag builds them.
    # The header check (every firmware_core header alone, -fno-exceptions -fno-rtti, strict warnings)
    # runs once, in the sanitizer tree below, under clang: a second compiler's warnings for the same cost.
    # RETRO_BUILD_TESTS is set explicitly: the main job configures this same tree with tests off.
    # RETRO_REQUIRE_TEST_PACKAGES: a missing test package fails here instead of leaving tests out.
    configure build/release Release -DRETRO_BUILD_TESTS=ON -DRETRO_REQUIRE_TEST_PACKAGES=ON \
      -DRETRO_BENCH_NATIVE=OFF -DRETRO_BUILD_BENCHMARKS=OFF -DRETRO_HEADER_CHECK=OFF
    timed build cmake --build build/release -j "$jobs"
    log "Release test suite"
    timed ctest ctest --test-dir build/release -j "$jobs" --output-on-failure --no-tests=error
    log "AddressSanitizer + UndefinedBehaviorSanitizer build"
    # The retro tool's own tests (labels tools, long) run in Release only, so the sanitizer tree does
    # not build the tool (about half of that tree's compile time).
    # Built with clang, not GCC: clang compiles this tree markedly faster at -O1 + ASan/UBSan (the figures:
    # docs/testing.md), and the code gets a second compiler's -Werror. Both compute the same bits (the fault campaign's Sanitize pin holds for both).
    # A tree configured earlier with another compiler is configured afresh (CMake cannot switch it).
    if [ -f build/sanitize/CMakeCache.txt ] && ! grep -q '^CMAKE_CXX_COMPILER:.*clang++' build/sanitize/CMakeCache.txt; then
      rm -rf build/sanitize
    fi
    mkdir -p build/sanitize
    configure build/sanitize Sanitize -DCMAKE_CXX_COMPILER=clang++ -DRETRO_HEADER_CHECK=ON \
      -DRETRO_BUILD_TESTS=ON -DRETRO_REQUIRE_TEST_PACKAGES=ON \
      -DRETRO_BUILD_BENCHMARKS=OFF -DRETRO_BUILD_HOST_TOOLS=OFF
    timed build cmake --build build/sanitize -j "$jobs"
    log "Sanitizer test suite (labels long, install, vm and embedded run in Release only)"
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
    export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
    timed ctest ctest --test-dir build/sanitize -j "$jobs" --output-on-failure --no-tests=error -LE 'long|install|vm|embedded'
    # ---- fuzzing (docs/fuzzing.md) -----------------------------------------------------------------
    # The libFuzzer tree is clang's (tests/fuzz is a standalone CMake project); each target then runs
    # RETRO_FUZZ_SECONDS (default 15) from its committed corpus, $jobs at a time. A crash, leak, timeout or
    # invariant violation fails the command; the reproducer is in build/fuzz/artifacts/.
    log "Fuzz build (clang, -fsanitize=fuzzer,address,undefined)"
    mkdir -p build/fuzz
    cmake -S tests/fuzz -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ > build/fuzz.configure.log 2>&1 ||
      { cat build/fuzz.configure.log; exit 1; }
    timed build cmake --build build/fuzz -j "$jobs"
    log "Fuzz short run (${RETRO_FUZZ_SECONDS:-15} s per target)"
    timed fuzz bash tests/fuzz/run_fuzzers.sh build/fuzz "${RETRO_FUZZ_SECONDS:-15}" "$jobs"
    # ---- end of fuzzing ---------------------------------------------------------------------------------
    log "all tests passed in $((SECONDS - start)) s"
    ;;
  *)
    echo "usage: host_tools/bootstrap.sh catch|test" >&2
    exit 2
    ;;
esac
