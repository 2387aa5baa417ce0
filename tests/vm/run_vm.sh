#!/usr/bin/env bash
# Boot the test VM (Debian kernel, busybox initramfs with can-utils and our test binaries) under QEMU
# TCG and run the SocketCAN tests on vcan0. Exit 0 on the PASS marker, 1 otherwise, 77 (skip) when
# qemu or busybox-static is missing. Never hangs: the guest runs under `timeout`.
# Usage: run_vm.sh <work-dir> <test-binary>[=<gtest filter>]...
# Env: RETRO_VM_CACHE (kernel cache, default ~/.cache/retro/vm), RETRO_VM_TIMEOUT (s, default 600).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
work=${1:?work dir}; shift
[ $# -gt 0 ] || { echo "run_vm: no test binaries" >&2; exit 1; }
command -v qemu-system-x86_64 >/dev/null || { echo "run_vm: qemu-system-x86_64 missing (qemu-system-x86): skipped"; exit 77; }
[ -x /bin/busybox ] || { echo "run_vm: /bin/busybox missing (busybox-static): skipped"; exit 77; }
command -v cpio >/dev/null || { echo "run_vm: cpio missing: skipped"; exit 77; }
cache=${RETRO_VM_CACHE:-${HOME:-/tmp}/.cache/retro/vm}
kdir=$(bash "$here/vm_kernel.sh" "$cache")
root="$work/initramfs"
rm -rf "$root"
mkdir -p "$root"/{bin,sbin,usr/bin,usr/sbin,lib/modules,tests,proc,sys,dev,tmp,etc}
cp /bin/busybox "$root/bin/busybox"
cp "$here/init.sh" "$root/init"
chmod +x "$root/init"
cp "$kdir"/modules/*.ko "$root/lib/modules/"
copy_with_libs() {  # copy_with_libs <binary> <dest-dir>
  cp "$1" "$2/"
  ldd "$1" 2>/dev/null | awk '{for (i = 1; i <= NF; ++i) if ($i ~ /^\//) print $i}' | while read -r lib; do
    mkdir -p "$root$(dirname "$lib")"
    [ -e "$root$lib" ] || cp -L "$lib" "$root$lib"
  done
}
for tool in cansend candump cangen; do copy_with_libs "$(command -v $tool)" "$root/usr/bin"; done
ipbin=$(command -v ip || true)
if [ -n "$ipbin" ]; then copy_with_libs "$ipbin" "$root/usr/sbin"; fi  # iproute2 (busybox ip lacks vcan)
for arg in "$@"; do  # <binary>[=<gtest filter>]: the filter goes beside it as <name>.filter
  t=${arg%%=*}
  copy_with_libs "$t" "$root/tests"
  if [ "$t" != "$arg" ]; then printf '%s\n' "${arg#*=}" > "$root/tests/$(basename "$t").filter"; fi
done
if [ -n "${RETRO_VM_EXTRA:-}" ]; then for x in $RETRO_VM_EXTRA; do copy_with_libs "$x" "$root/usr/bin"; done; fi
(cd "$root" && find . -print0 | cpio --null -o -H newc --quiet | gzip -1) > "$work/initramfs.cpio.gz"
kernel="$kdir/vmlinux"
[ -f "$kernel" ] || kernel="$kdir/bzImage"
log="$work/vm.log"
echo "run_vm: booting $(basename "$kdir") ($(basename "$kernel")) with $# test binaries"
t0=$SECONDS
set +e
timeout --kill-after=10 "${RETRO_VM_TIMEOUT:-600}" qemu-system-x86_64 -accel tcg -cpu max -m 1024 -smp 1 \
  -nographic -no-reboot -kernel "$kernel" -initrd "$work/initramfs.cpio.gz" \
  -append "console=ttyS0 panic=-1 loglevel=3 no_timer_check" > "$log" 2>&1 < /dev/null
rc=$?
set -e
cat "$log"
echo "run_vm: qemu exit $rc after $((SECONDS - t0)) s"
if grep -q '^RETRO_VM_RESULT: PASS' "$log"; then exit 0; fi
if [ $rc -eq 124 ] || [ $rc -eq 137 ]; then echo "run_vm: TIMEOUT"; fi
echo "run_vm: FAIL (no PASS marker)"
exit 1
