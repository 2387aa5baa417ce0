#!/usr/bin/env bash
# Fetch (once) and unpack the Debian kernel that linux-image-amd64 depends on, WITHOUT installing it:
#   apt-get download linux-image-<version>-amd64 ; dpkg -x ; vmlinux extracted from vmlinuz.
# Usage: vm_kernel.sh <cache-dir>   -> prints the directory holding vmlinux (or bzImage) and modules/.
# The cache survives between runs (default ~/.cache/retro/vm), so CI repeats skip the download; the
# package name is looked up each time because Debian renames it when the kernel ABI changes.
set -euo pipefail
cache=${1:?cache dir}
mkdir -p "$cache"
cd "$cache"
pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
if [ -z "$pkg" ]; then
  # apt lists not available: fall back to the newest package already cached
  deb=$(ls -1t linux-image-*-amd64_*.deb 2>/dev/null | head -1 || true)
  [ -n "$deb" ] || { echo "vm_kernel: cannot resolve linux-image-amd64 (apt-get update?) and nothing cached" >&2; exit 1; }
  pkg=${deb%%_*}
fi
version=${pkg#linux-image-}
out="$cache/$version"
if [ -f "$out/ready" ]; then echo "$out"; exit 0; fi
deb=$(ls -1 "${pkg}"_*.deb 2>/dev/null | head -1 || true)
if [ -z "$deb" ]; then
  echo "vm_kernel: downloading $pkg (not installing it)" >&2
  # apt's sandbox user cannot write into a private cache dir; the download itself is what we need.
  apt-get download -o APT::Sandbox::User=root "$pkg" >&2 || apt-get download "$pkg" >&2
  deb=$(ls -1 "${pkg}"_*.deb | head -1)
fi
rm -rf "$out.tmp"
mkdir -p "$out.tmp/root"
dpkg -x "$deb" "$out.tmp/root"
vmlinuz="$out.tmp/root/boot/vmlinuz-$version"
[ -f "$vmlinuz" ] || { echo "vm_kernel: $vmlinuz missing in $deb" >&2; exit 1; }
# extract-vmlinux: find each compressed-stream signature in the bzImage and try to decompress from
# there; the first result that is an ELF executable is the kernel.
try_extract() {  # try_extract <signature (printf escapes)> <decompress command...>
  local sig=$1; shift
  local off
  for off in $(LC_ALL=C grep -obUa "$(printf "$sig")" "$vmlinuz" 2>/dev/null | cut -d: -f1); do
    tail -c +$((off + 1)) "$vmlinuz" | "$@" > "$out.tmp/vmlinux" 2>/dev/null || true
    if [ "$(head -c 4 "$out.tmp/vmlinux" | od -An -c | tr -d ' ')" = "177ELF" ]; then return 0; fi
  done
  return 1
}
if try_extract '\3757zXZ' xz -dc --single-stream || try_extract '\037\213\010' gzip -dc ||
   try_extract '(\265/\375' zstd -dc || try_extract '\002!L\030' lz4 -dc; then
  echo "vm_kernel: extracted vmlinux" >&2
else
  echo "vm_kernel: could not extract vmlinux; booting the bzImage" >&2
  rm -f "$out.tmp/vmlinux"
fi
cp "$vmlinuz" "$out.tmp/bzImage"
mkdir -p "$out.tmp/modules"
base="$out.tmp/root/lib/modules/$version/kernel"
for m in drivers/net/can/dev/can-dev net/can/can net/can/can-raw drivers/net/can/vcan; do
  name=$(basename "$m")
  if [ -f "$base/$m.ko" ]; then cp "$base/$m.ko" "$out.tmp/modules/$name.ko"
  elif [ -f "$base/$m.ko.xz" ]; then xz -dc "$base/$m.ko.xz" > "$out.tmp/modules/$name.ko"
  elif [ -f "$base/$m.ko.zst" ]; then zstd -dc "$base/$m.ko.zst" > "$out.tmp/modules/$name.ko"
  else echo "vm_kernel: module $m missing" >&2; exit 1; fi
done
rm -rf "$out.tmp/root"
rm -rf "$out"
mv "$out.tmp" "$out"
touch "$out/ready"
echo "$out"
