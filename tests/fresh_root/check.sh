#!/usr/bin/env bash
# Both README commands on a fresh Debian 12 root, from a fresh clone, as a new user runs them.
#
#   sudo bash tests/fresh_root/check.sh [--test] [--keep] [--commit REV] [--root DIR] [--mirror URL]
#                                       [--pristine DIR]
#
# 1. debootstrap --variant=minbase bookworm into a new folder (no compiler, no CMake: only
#    ca-certificates and git, to clone), with /proc, /sys and /dev bound in; --pristine DIR copies such
#    a root made earlier by `debootstrap --variant=minbase --include=ca-certificates,git bookworm DIR`
#    and never entered, instead of downloading it again;
# 2. git clone of this repository (REV, default HEAD) into it;
# 3. `bash host_tools/bootstrap.sh catch` inside the chroot: exit status, the wall time of each phase
#    (packages, build, run), the packages it installed, that out/catch.png exists and that the summary
#    says CAUGHT;
# 4. with --test, then `bash host_tools/bootstrap.sh test` in the same root, with the same report.
#
# The report is printed and written to <root>/report.txt. Exit 0 when every step passed. The root is
# removed at the end unless --keep. It needs root (debootstrap, chroot, mount) and the Debian mirror;
# this machine's own packages play no part, so a missing install step shows here.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
run_tests=0 keep=0 rev=HEAD root="" mirror=http://deb.debian.org/debian pristine=""
while [ $# -gt 0 ]; do
  case "$1" in
    --test) run_tests=1 ;;
    --keep) keep=1 ;;
    --commit) rev=$2; shift ;;
    --root) root=$2; shift ;;
    --mirror) mirror=$2; shift ;;
    --pristine) pristine=$2; shift ;;
    *) echo "usage: $0 [--test] [--keep] [--commit REV] [--root DIR] [--mirror URL] [--pristine DIR]" >&2; exit 2 ;;
  esac
  shift
done
[ "$(id -u)" -eq 0 ] || { echo "check.sh: needs root (debootstrap, chroot, mount)" >&2; exit 2; }
command -v debootstrap >/dev/null || { echo "check.sh: needs debootstrap (apt-get install debootstrap)" >&2; exit 2; }
commit=$(git -C "$repo" rev-parse "$rev")
[ -n "$root" ] || root=$(mktemp -d /var/tmp/retro-fresh-root.XXXXXX)
mkdir -p "$root"
report="$root/report.txt"
: > "$report"
say() { printf '%s\n' "$*" | tee -a "$report"; }

mounted=()
cleanup() {
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -R -l "${mounted[$i]}" 2>/dev/null || true; done
  if [ "$keep" -eq 0 ]; then
    cp "$report" "/var/tmp/retro-fresh-root-report.txt" 2>/dev/null || true
    rm -rf --one-file-system "$root"
    echo "report kept in /var/tmp/retro-fresh-root-report.txt"
  fi
}
trap cleanup EXIT

t0=$SECONDS
if [ -n "$pristine" ]; then
  [ -x "$pristine/usr/bin/git" ] || { echo "check.sh: $pristine is not a minbase root with git" >&2; exit 2; }
  cp -a "$pristine/." "$root/"
else
  debootstrap --variant=minbase --include=ca-certificates,git bookworm "$root" "$mirror" > "$root.debootstrap.log" 2>&1 ||
    { tail -20 "$root.debootstrap.log"; exit 1; }
  mv "$root.debootstrap.log" "$root/debootstrap.log"
fi
# Recursive binds, so that the root sees what a booted machine has under /sys and /dev (the cgroup
# file system that slurmd needs, /dev/pts, /dev/shm).
mkdir -p "$root/proc" "$root/sys" "$root/dev"
mount --bind /proc "$root/proc"; mounted+=("$root/proc")
mount --rbind /sys "$root/sys"; mount --make-rslave "$root/sys"; mounted+=("$root/sys")
mount --rbind /dev "$root/dev"; mount --make-rslave "$root/dev"; mounted+=("$root/dev")
cp /etc/resolv.conf "$root/etc/resolv.conf" 2>/dev/null || true

in_root() {  # a clean login-like environment: nothing of this machine's leaks in
  chroot "$root" /usr/bin/env -i HOME=/root TERM=dumb LANG=C.UTF-8 \
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin bash -c "$1"
}
packages() { in_root "dpkg-query -W -f='\${Package}\n' | sort"; }

say "fresh Debian 12 root: $root (debootstrap minbase, $(packages | wc -l) packages, $((SECONDS - t0)) s)"
say "commit: $commit ($(git -C "$repo" log -1 --format=%s "$commit" | cut -c1-80))"
say "machine: $(nproc) cores, $(free -g | awk '/^Mem/ {print $2}') GiB, load $(cut -d' ' -f1-3 /proc/loadavg)"

mkdir -p "$root/work"
git clone -q --no-local "$repo" "$root/work/retro"
git -C "$root/work/retro" checkout -q "$commit"

failed=0
# phase <name> <command in the chroot>: runs it in the clone, reports exit, phase times, new packages.
phase() {
  local name=$1 cmd=$2 before after start rc
  before=$(packages)
  start=$SECONDS
  set +e
  in_root "cd /work/retro && $cmd" > "$root/$name.log" 2>&1
  rc=$?
  set -e
  after=$(packages)
  say ""
  say "== $cmd"
  say "exit status: $rc; wall time: $((SECONDS - start)) s"
  say "phases: $(grep -oE '^   \[[a-z]+: [0-9]+ s\]' "$root/$name.log" | sed -E 's/^ +\[(.*)\]/\1/' | paste -sd, - | sed 's/,/, /g')"
  local new
  new=$(comm -13 <(printf '%s\n' "$before") <(printf '%s\n' "$after"))
  say "packages installed: $(printf '%s\n' "$new" | grep -c . || true)"
  say "$(printf '%s\n' "$new" | paste -sd' ' - | fold -s -w 110 | sed 's/^/  /')"
  if [ "$rc" -ne 0 ]; then
    failed=1
    say "FAILED; the last lines of $root/$name.log:"
    tail -25 "$root/$name.log" | tee -a "$report"
  fi
  return 0
}

phase catch "bash host_tools/bootstrap.sh catch"
say "$(grep -E "^throw '.*: (CAUGHT|missed)$" -A6 "$root/catch.log" || echo 'no summary block')"
if [ -s "$root/work/retro/out/catch.png" ]; then
  say "out/catch.png: $(stat -c %s "$root/work/retro/out/catch.png") bytes"
else
  say "out/catch.png: MISSING"; failed=1
fi
grep -qE "^throw '.*: CAUGHT$" "$root/catch.log" || { say "the summary does not say CAUGHT"; failed=1; }

if [ "$run_tests" -eq 1 ]; then
  phase test "bash host_tools/bootstrap.sh test"
  say "$(grep -E 'tests passed|tests failed' "$root/test.log" | sed 's/^/  /')"
fi

say ""
if [ "$failed" -eq 0 ]; then say "fresh-root check PASSED in $((SECONDS - t0)) s"; else say "fresh-root check FAILED"; fi
exit "$failed"
